"""MinimumSpeedRouteTest: 4 checkpoints against the background speed, LB2 only (spec §2.8).

100 m route, 4 parts of 25 m: a checkpoint is evaluated when the progress since the last
one exceeds 25 m, i.e. at points 26, 52 and 78, and the last one at the end of the route
(progress > 95 %).
"""

import dataclasses

import pytest

from harness.criteria import RouteCriteria
from harness.criteria.base import RouteGeometry
from harness.criteria.min_speed import MinimumSpeedRouteTest
from metrics.profiles import LB2_CRITERIA
from metrics.records import EventKind


def _drive(kit, test, ego_speed, bg_speeds):
    town = kit.FakeTown()
    actors = kit.make_actors(bg_speeds)
    step = ego_speed / 20
    events, k = [], 0
    while step * k <= 100.25:
        tick = kit.make_tick(town, k / 20, step * k, speed=ego_speed, actors=actors)
        events += test.update(tick)
        k += 1
    return events + test.finish(tick)


def test_half_the_traffic_speed_fails_every_checkpoint(kit):
    test = MinimumSpeedRouteTest(RouteGeometry(kit.make_route(100.0)), LB2_CRITERIA)
    events = _drive(kit, test, 5.0, [10.0, 10.0])
    assert [e.kind for e in events] == [EventKind.MIN_SPEED] * 4
    assert [e.value for e in events] == [50.0] * 4
    assert test.checkpoint_values == [50.0] * 4


def test_faster_than_traffic_or_no_traffic_is_no_infraction(kit):
    fast = MinimumSpeedRouteTest(RouteGeometry(kit.make_route(100.0)), LB2_CRITERIA)
    assert _drive(kit, fast, 10.0, [4.0, 6.0]) == []
    assert fast.checkpoint_values == [200.0] * 4
    alone = MinimumSpeedRouteTest(RouteGeometry(kit.make_route(100.0)), LB2_CRITERIA)
    assert _drive(kit, alone, 5.0, []) == []
    assert alone.checkpoint_values == [100.0] * 4


def test_bench2drive_style_emits_every_checkpoint(kit):
    every = dataclasses.replace(LB2_CRITERIA, min_speed_emit_all=True)
    test = MinimumSpeedRouteTest(RouteGeometry(kit.make_route(100.0)), every)
    assert [e.value for e in _drive(kit, test, 10.0, [5.0])] == [200.0] * 4


@pytest.mark.parametrize("profile, expected", [("lb1", 0), ("longest6", 0), ("lb2", 4),
                                               ("lb21", 4)])
def test_only_lb2_profiles_monitor_minimum_speed(kit, profile, expected):
    town = kit.FakeTown()
    crit = RouteCriteria(profile, kit.make_route(100.0), town)
    actors = kit.make_actors([10.0])
    for k in range(402):  # 5 m/s up to x = 100.25
        crit.update(kit.make_state(k / 20, 0.25 * k, speed=5.0, actors=actors))
    crit.status_at_end()
    assert sum(e.kind is EventKind.MIN_SPEED for e in crit.events) == expected
