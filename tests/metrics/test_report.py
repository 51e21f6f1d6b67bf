"""Merging runs into a leaderboard; re-scoring a checkpoint."""

import math

import pytest

from metrics.io.run import write_run
from metrics.report import markdown_table, merge_runs, rescore, write_leaderboard


def _run(path, route, agent, suite, ds_per_rep, profile="lb1"):
    results = [route("0", rep, rc=ds) for rep, ds in enumerate(ds_per_rep)]
    write_run(path, results, agent=agent, suite=suite, profile=profile,
              repetitions=len(ds_per_rep), total_routes=len(ds_per_rep))
    return path


def test_merge_is_mean_std_over_all_evaluations(tmp_path, route):
    a = _run(tmp_path / "a", route, "expert", "s1", [60.0, 80.0])
    b = _run(tmp_path / "b", route, "expert", "s1", [70.0])
    c = _run(tmp_path / "c", route, "rule", "s1", [10.0])
    rows = merge_runs([a, b, c])
    assert [(r.agent, r.runs, r.evaluations) for r in rows] == [("expert", 2, 3), ("rule", 1, 1)]
    assert rows[0].ds == (70.0, pytest.approx(10.0))  # sample std of 60, 80, 70
    assert rows[1].ds == (10.0, 0.0)
    md = markdown_table(rows)
    assert "| Method | DS ↑ | RC ↑ | IS ↑ | evaluations |" in md
    assert "| expert | 70.00 ± 10.00 | 70.00 ± 10.00 | 1.00 ± 0.00 | 3 |" in md
    paths = write_leaderboard(tmp_path / "out" / "leaderboard.csv", rows)
    assert [p.name for p in paths] == ["leaderboard.csv", "leaderboard.md", "leaderboard.png"]
    assert all(p.is_file() for p in paths)


def test_merge_refuses_mixed_profiles(tmp_path, route):
    a = _run(tmp_path / "a", route, "x", "s", [50.0], "lb1")
    b = _run(tmp_path / "b", route, "x", "s", [50.0], "lb2")
    with pytest.raises(ValueError, match="different profiles"):
        merge_runs([a, b])


def test_rescore_our_file_both_ways(tmp_path, route, lb1_case, ev):
    _ = ev
    write_run(tmp_path, [lb1_case, route("1", rc=30.0)], agent="a", suite="s",
              profile="lb1", repetitions=1, total_routes=2)
    typed = rescore(tmp_path / "results.json")
    msgs = rescore(tmp_path / "results.json", messages_only=True)
    stored = dict(typed.stored)
    for rep in (typed, msgs):
        assert rep.recomputed.ds_mean == pytest.approx(stored["ds"])
        assert rep.recomputed.is_mean == pytest.approx(stored["is"])
        assert dict(rep.recomputed.per_km)["collisions_vehicle"] == pytest.approx(
            stored["collisions_vehicle"])
    assert (typed.source, msgs.source) == ("typed events", "messages")
    l6 = rescore(tmp_path / "results.json", "longest6")
    assert l6.profile == "longest6" and not math.isnan(l6.recomputed.ds_mean)
