"""ib-report as a subprocess: round trip, foreign files, bad input (one line, exit 2)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from metrics.io.run import write_run
from metrics.records import EventKind

ROOT = Path(__file__).resolve().parents[2]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "metrics.cli", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=60)


def _numbers(out: str) -> dict[str, tuple[str, str]]:
    rows = {}
    for line in out.splitlines()[2:]:
        m = re.match(r"^(.*?)\s{2,}(\S+)\s+(\S+)$", line)
        if m:
            rows[m[1].strip()] = (m[2], m[3])
    return rows


@pytest.fixture
def run_dir(tmp_path, route, ev, lb1_case):
    results = [
        lb1_case,
        route("1", rc=62.5, events=[ev(EventKind.STOP, other_id=4),
                                    ev(EventKind.OUTSIDE_ROUTE_LANES, value=12.34,
                                       detail=(("distance_m", 77.125),))]),
        route("2", 1, rc=100.0),
    ]
    write_run(tmp_path / "run", results, agent="expert", suite="longest6-like",
              profile="longest6", repetitions=2, total_routes=4)
    return tmp_path / "run"


def test_round_trip_rescore_gives_stored_numbers(run_dir):
    stored = json.loads((run_dir / "results.json").read_text())["_checkpoint"]["global_record"]
    for extra in ((), ("--messages-only",)):
        proc = _cli("--rescore", run_dir / "results.json", *extra)
        assert proc.returncode == 0, proc.stderr
        nums = _numbers(proc.stdout)
        for label, key in (("DS (mean over records)", "score_composed"),
                           ("RC (mean over records)", "score_route"),
                           ("IS (mean over records)", "score_penalty")):
            recomputed, on_file = nums[label]
            assert recomputed == on_file == f"{stored['scores'][key]:.3f}"
        assert nums["collisions_vehicle per km"][0] == nums["collisions_vehicle per km"][1]
        offroad = stored["infractions"]["outside_route_lanes"]
        assert nums["outside_route_lanes (off-road %)"][0] == f"{offroad:.3f}"
        assert "profile longest6" in proc.stdout


def test_rescore_under_another_profile_changes_is(run_dir):
    nums = _numbers(_cli("--rescore", run_dir / "results.json", "--profile", "lb1").stdout)
    recomputed, on_file = nums["IS (mean over records)"]
    assert float(recomputed) < float(on_file)  # the stop now costs 0.8


def test_legacy_per_km_option(run_dir):
    proc = _cli("--rescore", run_dir / "results.json", "--per-km", "legacy")
    assert proc.returncode == 0 and "per-km formula lb1-pre2020" in proc.stdout
    # lb1_case: 2 collisions / max(RC[%] 100 * 1000 m / 1000, 0.001) = 0.02 per "km"
    assert _numbers(proc.stdout)["collisions_vehicle per km"][0] == "0.020"


def test_leaderboard_merge(run_dir, tmp_path):
    out = tmp_path / "lb" / "leaderboard.csv"
    proc = _cli(run_dir, "--out", out)
    assert proc.returncode == 0, proc.stderr
    assert out.is_file() and out.with_suffix(".md").is_file() and out.with_suffix(".png").is_file()
    assert out.read_text().splitlines()[0].startswith("agent,suite,profile,runs,evaluations")


@pytest.mark.parametrize("args, needle", [
    (("--rescore", "{tmp}/nope.json"), "cannot read"),
    (("--rescore", "{tmp}/bad.json"), "not a leaderboard checkpoint JSON"),
    (("--rescore", "{tmp}/bad.json", "--profile", "lb9"), "choose one of: lb1, longest6, lb2"),
    (("--rescore", "{tmp}/bad.json", "--per-km", "x"), "unknown --per-km formula"),
    (("{tmp}",), "no results.json"),
    ((), "nothing to do"),
    (("--frobnicate",), "unrecognized arguments"),
])
def test_bad_input_one_line_exit_2(tmp_path, args, needle):
    (tmp_path / "bad.json").write_text('{"records": []}')
    proc = _cli(*(a.format(tmp=tmp_path) for a in args))
    assert proc.returncode == 2
    assert proc.stdout == ""
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr


def test_rewrite_gives_old_runs_the_current_format(run_dir, tmp_path):
    """--rewrite: summary.csv of an older format gets its new columns; records unchanged."""
    summary = run_dir / "summary.csv"
    header, row = summary.read_text().splitlines()
    cols, cells = header.split(","), row.split(",")
    old = [i for i, c in enumerate(cols) if c not in ("records", "complete")]
    summary.write_text(",".join(cols[i] for i in old) + "\n" + ",".join(cells[i] for i in old)
                       + "\n")  # the format before the two columns
    results = (run_dir / "results.json").read_text()
    proc = _cli("--rewrite", run_dir)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"rewrote {run_dir} (expert on longest6-like)\n"
    assert summary.read_text().splitlines() == [header, row]
    assert (run_dir / "results.json").read_text() == results
    assert not (tmp_path / "leaderboard.csv").exists()
    named = dict(zip(cols, cells))
    assert (named["records"], named["complete"]) == ("3", "0")  # 3 of 4 written


def test_rewrite_checks_every_dir_first(run_dir, tmp_path):
    before = (run_dir / "summary.csv").read_text()
    (run_dir / "summary.csv").write_text("stale\n")
    proc = _cli("--rewrite", run_dir, tmp_path / "nothing")
    assert proc.returncode == 2 and len(proc.stderr.splitlines()) == 1
    assert "nothing" in proc.stderr and "run directory" in proc.stderr
    assert (run_dir / "summary.csv").read_text() == "stale\n" != before  # untouched
    proc = _cli("--rewrite", "--rescore", run_dir / "results.json")
    assert proc.returncode == 2 and "--rewrite takes RUN_DIR" in proc.stderr


def test_help_is_plain_text(capsys):
    """--help shows a sentence, not the module docstring's reST markup."""
    from metrics.cli import main

    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    assert "Merge run directories into a leaderboard" in out and "``" not in out
