"""scripts/town_breakdown.py: per-town means and failures of hand-made records."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from metrics.io import write_run
from metrics.records import Event, EventKind, RouteResult, RouteStatus
from metrics.scoring import score_result

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "town_breakdown.py"
_spec = importlib.util.spec_from_file_location("town_breakdown", _PATH)
tb = importlib.util.module_from_spec(_spec)
sys.modules["town_breakdown"] = tb  # its dataclass looks its module up
_spec.loader.exec_module(tb)


def _record(rid: str, status: RouteStatus, rc: float, town: str, stopped_s: float | None,
            offlane_pct: float = 0.0) -> RouteResult:
    extras = {} if stopped_s is None else {"summary": {"time_stopped_s": stopped_s}}
    events = (Event(EventKind.OUTSIDE_ROUTE_LANES, 5.0, (0.0, 0.0, 0.0), value=offlane_pct),
              ) if offlane_pct else ()
    return RouteResult(rid, 0, status, events, rc, 100.0, 40.0, 0.0, town, "Clear", "Noon",
                       extras)


RECORDS = [
    # stood 1/4 of 40 s; off its lanes for 20 % of the 100 m it completed: 20 m
    _record("0", RouteStatus.COMPLETED, 100.0, "town02", 10.0, offlane_pct=20.0),
    _record("1", RouteStatus.AGENT_BLOCKED, 30.0, "town02", 30.0, offlane_pct=50.0),  # 3/4; 15 m
    _record("2", RouteStatus.AGENT_TIMED_OUT, 60.0, "town01", None),  # no extras
]


def test_breakdown_by_hand():
    rows = tb.breakdown([score_result(r, "lb1") for r in RECORDS])
    assert [r.town for r in rows] == ["town01", "town02"]
    t1, t2 = rows
    # LB1 scales IS by (1 - off-lane %): IS 0.8 and 0.5, DS 100 x 0.8 and 30 x 0.5
    assert (t2.records, t2.rc) == (2, pytest.approx(65.0))
    assert (t2.ds, t2.is_) == (pytest.approx(47.5), pytest.approx(0.65))
    assert t2.offlane_m == pytest.approx(35.0) and t1.offlane_m == 0.0
    assert t2.failures == {RouteStatus.AGENT_BLOCKED.value: 1}
    assert t2.stopped == pytest.approx(0.5)  # (1/4 + 3/4) / 2
    assert t1.failures == {RouteStatus.AGENT_TIMED_OUT.value: 1}
    assert t1.stopped != t1.stopped  # no record has stopped time: NaN
    assert "1 timed out" in tb.format_row(t1) and "n/a" in tb.format_row(t1)


def test_cli_prints_a_row_per_town(tmp_path, capsys):
    write_run(tmp_path / "run", RECORDS, agent="a", suite="s", profile="lb1", repetitions=1,
              total_routes=4)
    assert tb.main([str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert "3 of 4 records" in out[0]
    assert out[-1].split()[:8] == ["town02", "2", "47.50", "65.00", "0.65", "50.0%", "35.0", "1"]
    assert tb.main([str(tmp_path / "nope")]) == 2
    assert "pass an ib-eval run directory" in capsys.readouterr().err


def test_ds_and_rc_match_the_town_block_of_tables_csv():
    from metrics.io.tables import group_block

    scored = [score_result(r, "lb1") for r in RECORDS]
    block = group_block(scored, "town", ())  # header, one row per town, empty row
    head, rows = block[0], block[1:-1]
    ds_col, rc_col = head.index("score mean"), head.index("completion mean")
    ours = {r.town: r for r in tb.breakdown(scored)}
    assert [row[0] for row in rows] == sorted(ours)
    for row in rows:
        assert ours[row[0]].ds == pytest.approx(row[ds_col])
        assert ours[row[0]].rc == pytest.approx(row[rc_col])
