"""benchmarks/worker_threads.py: the table's medians and ratio, a smoke run."""

import importlib.util
import pathlib
import sys

from metrics.records import RouteResult, RouteStatus

ROOT = pathlib.Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("worker_threads",
                                               ROOT / "benchmarks" / "worker_threads.py")
bench = importlib.util.module_from_spec(_spec)
sys.modules["worker_threads"] = bench  # its dataclass looks its module up while it is made
_spec.loader.exec_module(bench)


def test_table_takes_medians_over_rounds_and_the_ratio_to_the_defaults():
    free = [bench.Round(100.0, 200.0, 150.0, ()), bench.Round(120.0, 200.0, 170.0, ()),
            bench.Round(300.0, 200.0, 400.0, ())]  # a slow outlier round
    capped = [bench.Round(90.0, 200.0, 130.0, ()), bench.Round(96.0, 200.0, 140.0, ()),
              bench.Round(84.0, 200.0, 120.0, ())]
    rows = bench.table([free, capped])
    cells = [[c.strip() for c in row.strip("|").split("|")] for row in rows[2:]]
    assert cells[0] == ["library defaults", "120.0", "850.0", "1.67", "1.00"]
    assert cells[1] == ["capped at 1", "90.0", "650.0", "2.22", "0.75"]


def test_comparable_drops_only_wall_times():
    r = RouteResult("0", 0, RouteStatus.COMPLETED, (), 100.0, 50.0, 12.0, 3.5, "town01",
                    "Clear", "Noon", extras={"wall_setup_s": 1.0, "summary": {"n": 1}})
    c = bench.comparable(r)
    assert c.duration_system_s == 0.0 and c.extras == {"summary": {"n": 1}}
    assert c.duration_game_s == 12.0


def test_smoke_run_writes_its_section_and_finds_the_same_records(tmp_path):
    out = tmp_path / "performance.md"
    out.write_text(f"# Performance\n\n## Worker thread pools\n{bench.BEGIN}\nold\n{bench.END}\n")
    assert bench.main(["--suite", "smoke", "--routes", "0", "--workers", "1", "--game-s", "1",
                       "--rounds", "1", "--out", str(out)]) == 0
    section = out.read_text().split(bench.BEGIN)[1].split(bench.END)[0]
    assert "old" not in section and "worker_threads.py --suite smoke --routes 0" in section
    assert "records are the same" in section
    assert "| library defaults |" in section and "| capped at 1 |" in section
