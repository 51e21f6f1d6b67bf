"""InRouteTest: deviation at 30 m, and more than 30 % of the route beyond 15 m (spec §2.1)."""

import pytest

from harness.criteria.base import RouteGeometry
from harness.criteria.in_route import InRouteTest
from metrics.records import EventKind


def test_30_m_from_the_route_window_is_a_deviation(kit):
    town = kit.FakeTown()
    test = InRouteTest(RouteGeometry(kit.make_route(100.0)))
    assert test.update(kit.make_tick(town, 0.0, 10.0)) == []
    assert test.update(kit.make_tick(town, 0.05, 10.0, kit.EAST_Y + 29.9)) == []
    events = test.update(kit.make_tick(town, 0.1, 10.0, kit.EAST_Y + 30.0))
    assert [e.kind for e in events] == [EventKind.ROUTE_DEVIATION]
    assert events[0].location == (10.0, kit.EAST_Y + 30.0, 0.0)
    assert test.ended


def test_more_than_30_percent_beyond_15_m_is_a_deviation(kit):
    # 20 m beside a 100 m route from x = 10 on, 0.5 m per tick. Closest point: on a tie
    # the later one, so each 1 m of progress from x = 10.5 adds 1 m out of the safe band:
    # 31 m (> 30 %) at x = 40.5.
    town = kit.FakeTown()
    test = InRouteTest(RouteGeometry(kit.make_route(100.0)))
    fired_at = None
    for k in range(200):
        x = 0.5 * k
        y = kit.EAST_Y + (20.0 if x >= 10.0 else 0.0)
        if test.update(kit.make_tick(town, k / 20, x, y)):
            fired_at = x
            break
    assert fired_at == 40.5
    assert test.out_route_distance == pytest.approx(31.0)


def test_driving_14_m_beside_the_route_is_safe(kit):
    town = kit.FakeTown()
    test = InRouteTest(RouteGeometry(kit.make_route(100.0)))
    for k in range(200):
        assert test.update(kit.make_tick(town, k / 20, 0.5 * k, kit.EAST_Y + 14.0)) == []
    assert test.out_route_distance == 0.0
