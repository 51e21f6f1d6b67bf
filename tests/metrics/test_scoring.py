"""Per-route IS / DS / status / messages against hand-worked leaderboard cases."""

import math

import pytest

from metrics.records import ActorKind, EventKind, RouteStatus
from metrics.scoring import (
    event_message,
    infraction_lists,
    infraction_score,
    route_status,
    score_result,
)

K = EventKind


def test_issue_case_lb1(lb1_case):
    # 0.6^2 (2 vehicle collisions) * 0.7 (red light) * (1 - 10/100)
    expected = 0.6**2 * 0.7 * 0.9
    assert infraction_score(lb1_case.events, "lb1") == pytest.approx(expected, abs=1e-12)
    s = score_result(lb1_case, "lb1")
    assert s.is_ == pytest.approx(0.2268)
    assert s.ds == pytest.approx(22.68)
    assert s.count("collisions_vehicle") == 2 and s.count("red_light") == 1
    assert s.offlane_m == 100.0


def test_longest6_stop_penalty_is_one(route, ev):
    r = route(events=[ev(K.STOP, other_id=7)])
    assert infraction_score(r.events, "longest6") == 1.0
    assert infraction_score(r.events, "lb1") == pytest.approx(0.8)
    # still logged under longest6
    assert score_result(r, "longest6").count("stop_infraction") == 1


def test_every_lb1_factor(route, ev):
    kinds = [K.COLLISION_PEDESTRIAN, K.COLLISION_LAYOUT, K.STOP]
    r = route(events=[ev(k) for k in kinds])
    assert infraction_score(r.events, "lb1") == pytest.approx(0.5 * 0.65 * 0.8)


def test_lb2_min_speed_decreases_form(route, ev):
    # 'decreases': IS *= 1 - (1 - 0.7) * (1 - p/100): p=80 -> 0.94, p=50 -> 0.85
    r = route(events=[ev(K.MIN_SPEED, value=80.0), ev(K.MIN_SPEED, value=50.0)])
    assert infraction_score(r.events, "lb2") == pytest.approx(0.94 * 0.85)
    assert infraction_score(r.events, "lb1") == 1.0  # LB1 has no min speed


def test_lb2_scenario_timeout_and_yield(route, ev):
    r = route(events=[ev(K.SCENARIO_TIMEOUT), ev(K.YIELD_EMERGENCY)])
    assert infraction_score(r.events, "lb2") == pytest.approx(0.49)
    assert infraction_score(r.events, "lb1") == 1.0


def test_lb21_harmonic_form(lb1_case, route, ev):
    # S = 0.7 + 0.7 + 0.4 = 1.8 ; IS = (1 - 0.1) / (1 + 1.8)
    assert infraction_score(lb1_case.events, "lb21") == pytest.approx(0.9 / 2.8)
    # min speed weight 0.4 * (1 - 50/100) = 0.2 -> 1 / 1.2
    r = route(events=[ev(K.MIN_SPEED, value=50.0)])
    assert infraction_score(r.events, "lb21") == pytest.approx(1 / 1.2)
    assert infraction_score((), "lb21") == 1.0


def test_ds_never_negative_and_terminal_events_free(route, ev):
    r = route(status=RouteStatus.ROUTE_DEVIATION, rc=37.5,
              events=[ev(K.ROUTE_DEVIATION), ev(K.OUTSIDE_ROUTE_LANES, value=100.0)])
    s = score_result(r, "lb1")
    assert s.is_ == 0.0 and s.ds == 0.0 and s.rc == 37.5
    assert s.status == "Failed - Agent deviated from the route"


def test_percentage_kind_without_value_is_an_error(route, ev):
    with pytest.raises(ValueError, match="outside_route_lanes"):
        infraction_score([ev(K.OUTSIDE_ROUTE_LANES)], "lb1")


def test_status_perfect_only_under_lb2(route, ev):
    assert route_status(RouteStatus.COMPLETED, 0, "lb2") is RouteStatus.PERFECT
    assert route_status(RouteStatus.COMPLETED, 1, "lb2") is RouteStatus.COMPLETED
    assert route_status(RouteStatus.PERFECT, 0, "lb1") is RouteStatus.COMPLETED
    assert route_status(RouteStatus.AGENT_BLOCKED, 0, "lb2") is RouteStatus.AGENT_BLOCKED
    # a min-speed entry breaks Perfect (LB2 counts every infraction list)
    r = route(events=[ev(K.MIN_SPEED, value=90.0)])
    assert score_result(r, "lb2").status == "Completed"
    assert score_result(route(), "lb2").status == "Perfect"


def test_lb2_rounds_to_6_digits(route, ev):
    r = route(rc=33.3333333333, events=[ev(K.MIN_SPEED, value=12.3456789)])
    s = score_result(r, "lb2")
    assert s.rc == 33.333333 and s.is_ == round(1 - 0.3 * (1 - 0.123456789), 6)


def test_messages_carla_wording(lb1_case, route, ev):
    lists = infraction_lists(lb1_case, "lb1")
    assert lists["collisions_vehicle"][0] == (
        "Agent collided against object with type=vehicle.* and id=12 at (x=10.0, y=-2.5, z=0.0)"
    )
    assert lists["red_light"] == ["Agent ran a red light 42 at (x=120.25, y=4.0, z=0.0)"]
    assert lists["outside_route_lanes"] == [
        "Agent went outside its route lanes for about 100.0 meters (10.0% of the completed route)"
    ]
    assert set(lists) == {
        "collisions_layout", "collisions_pedestrian", "collisions_vehicle", "outside_route_lanes",
        "red_light", "route_dev", "route_timeout", "stop_infraction", "vehicle_blocked",
    }
    loc = (1.23456, -7.0004, 0.5)
    assert event_message(ev(K.STOP, loc=loc, other_id=3)) == (
        "Agent ran a stop with id=3 at (x=1.235, y=-7.0, z=0.5)"
    )
    assert event_message(ev(K.ROUTE_DEVIATION, loc=loc)).startswith(
        "Agent deviated from the route at (x=1.235"
    )
    assert event_message(ev(K.VEHICLE_BLOCKED, loc=loc)) == (
        "Agent got blocked at (x=1.235, y=-7.0, z=0.5)"
    )
    assert event_message(ev(K.ROUTE_TIMEOUT)) == "Route timeout."
    assert event_message(ev(K.MIN_SPEED, value=72.054)) == (
        "Average speed is 72.05% of the surrounding traffic's one"
    )
    assert event_message(ev(K.COLLISION_LAYOUT)).startswith(
        "Agent collided against object with type=static.* and id=0 at"
    )
    assert "type=walker.*" in event_message(ev(K.COLLISION_PEDESTRIAN, cls=ActorKind.PEDESTRIAN))


def test_offlane_metres_default_from_completed_length(route, ev):
    # no distance detail: p/100 of the completed route (RC/100 * L) = 0.2 * 0.5 * 1000 m
    r = route(rc=50.0, events=[ev(K.OUTSIDE_ROUTE_LANES, value=20.0)])
    assert score_result(r, "lb1").offlane_m == pytest.approx(100.0)
    message = infraction_lists(r, "lb1")["outside_route_lanes"][0]
    assert "for about 100.0 meters (20.0% of" in message


def test_lb2_keys_hold_lb2_kinds(route, ev):
    r = route(events=[ev(K.MIN_SPEED, value=50.0)])
    assert infraction_lists(r, "lb2")["min_speed_infractions"]
    assert "min_speed_infractions" not in infraction_lists(r, "lb1")
    assert not math.isnan(score_result(r, "lb2").ds)
