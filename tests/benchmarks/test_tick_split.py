"""benchmarks/tick_split.py: the split's arithmetic, the timers' clean-up, a smoke run."""

import importlib.util
import pathlib
from collections import Counter, defaultdict

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("tick_split", ROOT / "benchmarks" / "tick_split.py")
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


def test_rows_per_game_second_with_each_parents_rest():
    total = {"sensors": 2.0, "cameras: rasterise": 0.5, "cameras: shading": 0.7,
             "LiDAR sweep": 0.3, "agent run_step": 3.0, "tick": 1.0, "World.step": 0.9}
    calls = Counter({k: 4 for k in total})
    rows = dict((label, (ms, n)) for label, ms, n in bench.split_rows(total, calls, 10.0, 6.5))
    assert rows["sensors"] == (200.0, 4)
    assert rows["  cameras: rasterise"] == (50.0, 4)
    assert abs(rows["  sensors, other"][0] - 50.0) < 1e-9  # 2.0 - 0.5 - 0.7 - 0.3 s
    assert rows["agent run_step"] == (300.0, 4)
    assert "  agent run_step, other" not in rows  # no part of it was timed (privileged agent)
    assert abs(rows["  tick, other"][0] - 10.0) < 1e-9
    assert abs(rows["runner loop, other"][0] - 50.0) < 1e-9  # 6.5 - (2 + 3 + 1) s


def test_timers_count_calls_and_put_the_methods_back():
    from harness.world.world import World

    before = World.__dict__["step"]
    total, calls = defaultdict(float), Counter()
    with bench.timers(total, calls):
        assert World.__dict__["step"] is not before
    assert World.__dict__["step"] is before
    assert sum(calls.values()) == 0


def test_smoke_run_writes_only_its_section(tmp_path):
    out = tmp_path / "performance.md"
    out.write_text(f"# Performance\n\n## Sensors\n<!-- sensors:begin -->\nkeep me\n"
                   f"<!-- sensors:end -->\n\n## Closed-loop tick split\n{bench.BEGIN}\nold\n"
                   f"{bench.END}\n")
    five = tmp_path / "five.json"
    five.write_text('{"model_every": 4}')
    assert bench.main(["--suite", "smoke", "--route", "0", "--game-s", "1", "--agent-configs",
                       "default", str(five), "--out", str(out)]) == 0
    text = out.read_text()
    section = text.split(bench.BEGIN)[1].split(bench.END)[0]
    assert "old" not in section and "tick_split.py --suite smoke --route 0" in section
    assert "`default`: ms per game s (calls) | `five`: ms per game s (calls) |" in section
    rows = {line.split(" | ")[0].strip("| ").replace("&nbsp;", ""): line.split(" | ")[1:]
            for line in section.splitlines() if line.startswith("| ")}
    for row in ("sensors", "cameras: rasterise", "agent run_step", "model forward",
                "controller", "World.step", "**loop, all**", "real time, one core"):
        assert row in rows, row
    # 1 game s at 20 Hz: 20 ticks each; the model at 10 Hz, then at 5 Hz
    assert rows["tick"][0].endswith("(20)") and rows["tick"][1].rstrip(" |").endswith("(20)")
    assert rows["model forward"][0].endswith("(10)")
    assert rows["model forward"][1].rstrip(" |").endswith("(5)")
    assert "<!-- sensors:begin -->\nkeep me\n<!-- sensors:end -->" in text


def test_table_aligns_the_parts_of_configs_by_name():
    a = [("sensors", 100.0, 4), ("  LiDAR sweep", 20.0, 2), ("tick", 50.0, 4)]
    b = [("sensors", 60.0, 4), ("tick", 40.0, 4)]
    out = bench.table(["a", "b"], [a, b])
    assert out[2] == "| sensors | 100.0 (4) | 60.0 (4) |"
    assert out[3] == "| &nbsp;&nbsp;LiDAR sweep | 20.0 (2) |  |"
    assert out[-3] == "| **loop, all** | **150.0** | **100.0** |"
    assert out[-1] == "| real time, one core | 6.67x | 10.00x |"


def test_median_rows_take_each_parts_median_over_rounds():
    rounds = [[("sensors", 100.0, 4), ("tick", 10.0, 4)],
              [("sensors", 300.0, 4), ("tick", 30.0, 4)],
              [("sensors", 200.0, 4), ("tick", 20.0, 4)]]
    assert bench.median_rows(rounds) == [("sensors", 200.0, 4), ("tick", 20.0, 4)]
