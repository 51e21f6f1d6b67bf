"""Global means, std, repetitions and the five per-km formulas (metrics spec §1.5-§1.6)."""

import math

import pytest

from metrics.aggregate import (
    LEGACY,
    PerKmFormula,
    global_scores,
    mean_std,
    per_km,
    repetition_stats,
)
from metrics.records import EventKind, RouteStatus
from metrics.scoring import ScoredRoute, score_result

K = EventKind


def _rec(rc, length, n_veh=0, off_m=0.0, n_off=0, rep=0, ds=None, is_=1.0, rid="0"):
    return ScoredRoute(
        route_id=rid, repetition=rep, status="Completed", rc=rc, is_=is_,
        ds=rc * is_ if ds is None else ds, route_length_m=length, duration_game_s=1.0,
        duration_system_s=1.0,
        counts=(("collisions_vehicle", n_veh), ("outside_route_lanes", n_off)),
        offlane_m=off_m,
    )


# The documented example (docs/metrics.md "Per km"): three records.
#   r1: RC 50 %, L 2000 m, 2 vehicle collisions, 100 m off-lane (one off-lane entry)
#   r2: RC 0 %,  L 1000 m, 1 vehicle collision
#   r3: RC 100 %, L 500 m, 1 vehicle collision
# km driven = 1.0 + 0 + 0.5 = 1.5 km
DOC = [_rec(50, 2000, 2, 100.0, 1), _rec(0, 1000, 1), _rec(100, 500, 1)]
KEYS = ("collisions_vehicle", "outside_route_lanes")


@pytest.mark.parametrize(
    "formula, veh, off",
    [
        (PerKmFormula.RESULT_PARSER, 4 / 1.5, 100 * 0.1 / 1.5),  # 2.667 /km, 6.667 %
        (PerKmFormula.LB2, 4 / 1.5, 0.1),  # off-lane = km, not divided
        (PerKmFormula.LB1_FINAL, 2 / 1.0 + 1 / 0.5, 1 / 1.0),  # RC=0 route skipped: 4.0
        (PerKmFormula.LB1_STABLE, 2 / 1.0 + 1 / 0.001 + 1 / 0.5, 1.0),  # 1004.0 ('5000' bug)
        (PerKmFormula.LB1_PRE2020, 2 / 100 + 1 / 0.001 + 1 / 50, 1 / 100),  # 1000.04
    ],
)
def test_per_km_formulas_documented_values(formula, veh, off):
    got = per_km(DOC, KEYS, formula)
    assert got["collisions_vehicle"] == pytest.approx(veh)
    assert got["outside_route_lanes"] == pytest.approx(off)


def test_legacy_is_the_local_leaderboard_formula():
    assert LEGACY is PerKmFormula.LB1_PRE2020


def test_global_mean_includes_failed_and_missing_routes(route, ev):
    ok = score_result(route("0"), "lb1")  # DS 100
    failed = score_result(route("1", status=RouteStatus.SIMULATION_CRASHED, rc=0.0), "lb1")
    g = global_scores([ok, failed], total_routes=4)  # two more records never written
    assert g.n_records == 4
    assert g.ds_mean == pytest.approx(25.0) and g.rc_mean == pytest.approx(25.0)
    assert g.is_mean == pytest.approx(0.5)  # the crashed record has IS 1; missing ones 0
    # sample std of [100, 0, 0, 0]: sqrt((75^2 + 3 * 25^2) / 3) = 50
    assert g.ds_std == pytest.approx(50.0)


def test_global_mean_is_not_length_weighted():
    g = global_scores([_rec(100, 10_000), _rec(0, 10)])
    assert g.ds_mean == 50.0


def test_mean_std_conventions():
    assert mean_std([3.0]) == (3.0, 0.0)
    assert mean_std([1.0, 3.0]) == (2.0, pytest.approx(math.sqrt(2)))
    assert all(math.isnan(x) for x in mean_std([]))


def test_repetition_stats():
    recs = [_rec(100, 1, rep=0, rid="a"), _rec(50, 1, rep=0, rid="b"),
            _rec(80, 1, rep=1, rid="a"), _rec(30, 1, rep=1, rid="b")]
    s = repetition_stats(recs, routes_per_repetition=2)
    assert s.repetitions == 2
    assert [row[1] for row in s.per_repetition] == [75.0, 55.0]
    assert s.ds == (65.0, pytest.approx(math.sqrt(200)))
    # a repetition that misses a route counts it as 0
    s2 = repetition_stats(recs[:3], routes_per_repetition=2)
    assert [row[1] for row in s2.per_repetition] == [75.0, 40.0]


def test_offroad_pct_and_km(lb1_case):
    g = global_scores([score_result(lb1_case, "lb1")])
    assert g.km_driven == pytest.approx(1.0)
    assert g.offroad_pct == pytest.approx(10.0)
    assert dict(g.per_km)["collisions_vehicle"] == pytest.approx(2.0)
