"""RouteCriteria: terminal statuses, CARLA's wording, end-of-route events, per-tick cost."""

import math

import pytest

from harness.criteria import Event, EventKind, RouteCriteria, RouteStatus
from harness.world.layout import LightState, StopLine, TrafficLight
from harness.world.state import Collision
from metrics.records import ActorKind


def _drive(kit, crit, xs, y=None, speed=10.0, t0=0.0, **kw):
    y = kit.EAST_Y if y is None else y
    status = None
    for k, x in enumerate(xs):
        _, status = crit.update(kit.make_state(t0 + k / 20, x, y, speed=speed, **kw))
        if status is not None:
            return status, t0 + k / 20
    return status, None


FULL = [0.5 * k for k in range(202)]  # x = 0 .. 100.5 over a 100 m route


@pytest.mark.parametrize("profile, wording", [("lb1", "Completed"), ("longest6", "Completed"),
                                              ("lb2", "Perfect"), ("lb21", "Perfect")])
def test_a_clean_completed_route(kit, profile, wording):
    crit = RouteCriteria(profile, kit.make_route(100.0), kit.FakeTown())
    status, t = _drive(kit, crit, FULL)
    assert status.value == wording and t == pytest.approx(201 / 20)
    assert crit.route_completion == 100.0 and crit.events == ()
    assert crit.status_at_end() is status
    assert crit.update(kit.make_state(20.0, 0.0)) == ([], status)  # ended: no more updates


def test_lb2_completed_with_an_infraction_is_not_perfect(kit):
    crit = RouteCriteria("lb2", kit.make_route(100.0), kit.FakeTown())
    crit.update(kit.make_state(0.0, 0.0, collisions=[
        Collision(3, ActorKind.VEHICLE, (1.0, -1.75, 0.5), 10.0, 0.0)]))
    status, _ = _drive(kit, crit, FULL[1:], t0=0.05)
    assert status is RouteStatus.COMPLETED and status.value == "Completed"
    assert [e.kind for e in crit.events] == [EventKind.COLLISION_VEHICLE]


def test_deviation_ends_the_route(kit):
    crit = RouteCriteria("lb1", kit.make_route(100.0), kit.FakeTown())
    _drive(kit, crit, [0.5 * k for k in range(21)])
    events, status = crit.update(kit.make_state(1.05, 10.5, kit.EAST_Y + 40.0))
    assert status.value == "Failed - Agent deviated from the route"
    # the terminal tick also closes the off-lane account: point 10 was passed 40 m off
    # the lane, 1 m of the 10 m completed
    assert [e.kind for e in events] == [EventKind.ROUTE_DEVIATION, EventKind.OUTSIDE_ROUTE_LANES]
    assert events[1].value == pytest.approx(10.0)
    assert crit.status_at_end().value == "Failed - Agent deviated from the route"


def test_blocked_ends_the_route(kit):
    # 300 m route: the timeout (int(0.8 * 300 + 5) = 245 s) comes later
    crit = RouteCriteria("lb1", kit.make_route(300.0), kit.FakeTown())
    status, t = _drive(kit, crit, [5.0] * 4000, speed=0.0)
    assert status.value == "Failed - Agent got blocked" and t == pytest.approx(180.05)
    assert crit.route_completion == pytest.approx(100.0 * 4 / 300)  # window: 2 points/tick


def test_timeout_ends_the_route(kit):
    # 123.4 m route: int(0.8 * 123.4 + 5) = 103 s; crawling at 0.2 m/s is not blocked
    crit = RouteCriteria("lb1", kit.make_route(123.4), kit.FakeTown())
    status, t = _drive(kit, crit, [0.01 * k for k in range(3000)], speed=0.2)
    assert status.value == "Failed - Agent timed out" and t == pytest.approx(103.05)
    assert crit.events[-1].kind is EventKind.ROUTE_TIMEOUT


def test_status_when_the_runner_stops_the_route(kit):
    crit = RouteCriteria("lb2", kit.make_route(100.0), kit.FakeTown())
    _drive(kit, crit, [0.5 * k for k in range(40)])
    assert crit.status_at_end().value == "Failed"
    crashed = RouteCriteria("lb1", kit.make_route(100.0), kit.FakeTown())
    _drive(kit, crashed, [0.5 * k for k in range(40)])
    assert crashed.status_at_end(RouteStatus.AGENT_CRASHED).value == "Failed - Agent crashed"
    with pytest.raises(ValueError):
        RouteCriteria("lb1", kit.make_route(100.0), kit.FakeTown()).status_at_end(
            RouteStatus.COMPLETED)


def test_off_lane_event_comes_with_the_end_of_the_route(kit):
    crit = RouteCriteria("lb1", kit.make_route(100.0), kit.FakeTown())
    for k, x in enumerate(FULL[:-1]):
        y = kit.EAST_Y - (3.5 if 20.0 <= x < 30.0 else 0.0)
        events, status = crit.update(kit.make_state(k / 20, x, y))
        assert status is None and all(e.kind is not EventKind.OUTSIDE_ROUTE_LANES
                                      for e in events)
    assert crit.outside_lanes_percentage == pytest.approx(10.0 / 99.0 * 100.0)
    events, status = crit.update(kit.make_state(201 / 20, 100.5, kit.EAST_Y))
    assert status is RouteStatus.COMPLETED
    assert [(e.kind, round(e.value, 3)) for e in events] == [
        (EventKind.OUTSIDE_ROUTE_LANES, 10.0)]  # 10 m of the 100 m completed
    assert all(isinstance(e, Event) for e in crit.events)


def test_a_red_light_through_the_suite(kit):
    line = StopLine(kit.AB, (100.0, -3.5), (100.0, 0.0), 100.0)
    town = kit.FakeTown(traffic_lights=[TrafficLight(5, 1, (100.0, -5.0, 5.0), math.pi,
                                                     (line,), 0)])
    crit = RouteCriteria("lb1", kit.make_route(200.0), town)
    _drive(kit, crit, [0.5 * k for k in range(300)], lights={5: LightState.RED})
    assert [e.kind for e in crit.events] == [EventKind.RED_LIGHT]


def test_unknown_profile_is_refused(kit):
    with pytest.raises(KeyError, match="unknown scoring profile"):
        RouteCriteria("lb3", kit.make_route(100.0), kit.FakeTown())


def test_per_tick_map_queries_are_bounded(kit):
    # one lane query per tick for the ego (+1 for the tail near a red light): no scan of
    # the route or of the lanes per tick
    town = kit.FakeTown()
    crit = RouteCriteria("lb2", kit.make_route(300.0), town)
    _drive(kit, crit, [0.5 * k for k in range(500)])
    assert town.calls <= 500


def test_profiles_map_to_their_criteria_code():
    from harness.criteria.base import CodeVersion
    from harness.criteria.suite import code_version
    from metrics.profiles import get_profile

    assert [code_version(get_profile(p).criteria) for p in ("lb1", "longest6", "lb2", "lb21")] \
        == [CodeVersion.LB1, CodeVersion.LB1, CodeVersion.LB2, CodeVersion.LB2]
