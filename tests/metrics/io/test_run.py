"""write_run / read_run: the run directory the runner rewrites after every route."""

import csv
import json

import pytest

from metrics.io.leaderboard_json import LeaderboardFormatError
from metrics.io.run import read_run, write_run


def test_write_run_files_and_resume(tmp_path, route, lb1_case):
    results = [lb1_case, route("1", rc=50.0)]
    write_run(tmp_path, results, agent="expert", suite="town05-short", profile="lb1",
              repetitions=1, total_routes=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "results.json", "routes.csv", "run.json", "summary.csv", "tables.csv"]
    back, meta = read_run(tmp_path)
    assert back == results and meta.total_routes == 3 and meta.profile == "lb1"
    assert json.loads((tmp_path / "run.json").read_text())["agent"] == "expert"
    rows = list(csv.DictReader((tmp_path / "routes.csv").open()))
    assert [r["route_id"] for r in rows] == ["0", "1"]
    summary = next(csv.DictReader((tmp_path / "summary.csv").open()))
    # (22.68 + 50 + 0 for the missing route) / 3
    assert float(summary["ds_mean"]) == pytest.approx((22.68 + 50) / 3)
    assert summary["routes"] == "3" and float(summary["ds_std"]) == 0.0
    assert (summary["records"], summary["complete"]) == ("2", "0")  # stopped early: flagged
    write_run(tmp_path, [*results, route("2")], agent="expert", suite="town05-short",
              profile="lb1", repetitions=1, total_routes=3)
    summary = next(csv.DictReader((tmp_path / "summary.csv").open()))
    assert (summary["records"], summary["complete"]) == ("3", "1")


def test_bad_arguments(tmp_path, route):
    with pytest.raises(KeyError, match="lb1, longest6"):
        write_run(tmp_path, [route()], agent="a", suite="s", profile="nope", repetitions=1,
                  total_routes=1)
    with pytest.raises(ValueError):
        write_run(tmp_path, [route()], agent="a", suite="s", profile="lb1", repetitions=0,
                  total_routes=1)
    with pytest.raises(LeaderboardFormatError, match="run directory"):
        read_run(tmp_path)
