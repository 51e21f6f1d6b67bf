"""tables.csv in TransFuser result_parser's layout."""

import math

import pytest

from metrics.io.tables import table_rows
from metrics.records import RouteStatus
from metrics.scoring import score_result


def test_layout_and_population_std(route, lb1_case):
    a = score_result(lb1_case, "lb1")  # route 0 rep 0: DS 22.68
    b = score_result(route("0", 1, rc=50.0), "lb1")  # route 0 rep 1: DS 50
    c = score_result(route("1", 0, RouteStatus.AGENT_TIMED_OUT, rc=10.0, town="town02"), "lb1")
    rows = table_rows([a, b, c], "lb1")
    assert rows[0][0] == "Avg. driving score"
    assert rows[0][1] == pytest.approx((22.68 + 50 + 10) / 3)
    assert rows[4] == ["Collisions with vehicles", pytest.approx(2 / (1.0 + 0.5 + 0.1))]
    assert rows[8][0] == "Off-road infractions"
    assert rows[8][1] == pytest.approx(100 * 0.1 / 1.6)
    assert rows[12] == [""]
    head = rows[13]
    assert head[:6] == ["route", "town", "weather", "daytime", "score mean", "score std"]
    assert head[12:14] == ["collisions_layout mean", "collisions_layout std"]
    route0 = rows[14]
    assert route0[:4] == ["RouteScenario_0", "town01", "Wet", "Noon"]
    # numpy-style population std of [22.68, 50]: |50 - 22.68| / 2
    assert route0[4] == pytest.approx(36.34) and route0[5] == pytest.approx(13.66)
    town_head = rows.index(["town"] + head[4:])
    assert rows[town_head + 1][0] == "town01" and rows[town_head + 2][0] == "town02"
    status_head = rows.index(["status"] + head[4:])
    assert rows[status_head + 1][0] == "Completed"
    loc = rows.index(["town", "weather", "daylight", "infraction type", "x", "y", "z"])
    assert rows[loc + 1] == ["town01", "Wet", "Noon", "collisions_vehicle", 10.0, -2.5, 0.0]
    assert rows[-1] == [""] and len(rows) - loc - 2 == 3  # 2 collisions + 1 red light


def test_route_groups_sorted_numerically(route):
    recs = [score_result(route(str(i)), "lb1") for i in (10, 2, 1)]
    rows = table_rows(recs, "lb1")
    i = rows.index(next(r for r in rows if r and r[0] == "route"))
    assert [rows[i + k][0] for k in (1, 2, 3)] == [
        "RouteScenario_1", "RouteScenario_2", "RouteScenario_10"]


def test_empty_run_has_header_rows_only():
    rows = table_rows([], "lb1")
    assert math.isnan(rows[0][1]) and rows[-1] == [""]
