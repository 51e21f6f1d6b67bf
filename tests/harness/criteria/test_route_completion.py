"""RouteCompletionTest: the dot-product window and the completion rule (metrics spec §2.5)."""

import pytest

from harness.criteria.base import RouteGeometry
from harness.criteria.route_completion import RouteCompletionTest
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA


def _drive(kit, test, xs, y=None):
    town = kit.FakeTown()
    y = kit.EAST_Y if y is None else y
    for k, x in enumerate(xs):
        test.update(kit.make_tick(town, k / 20, x, y))
    return test


def test_rc_follows_the_passed_points_and_completes_past_the_end(kit):
    test = RouteCompletionTest(RouteGeometry(kit.make_route(100.0)), LB1_CRITERIA)
    _drive(kit, test, [0.5 * k for k in range(102)])  # x = 0 .. 50.5
    assert test.index == 50 and test.percentage == pytest.approx(50.0)
    _drive(kit, test, [50.5 + 0.5 * k for k in range(100)])  # .. 100.0: point 100 not passed
    assert test.index == 99 and test.percentage == pytest.approx(99.0)
    assert not test.completed  # RC must be > 99 %
    _drive(kit, test, [100.5])
    assert test.completed and test.ended and test.percentage == 100.0


def test_not_completed_farther_than_10_m_from_the_end(kit):
    test = RouteCompletionTest(RouteGeometry(kit.make_route(100.0)), LB1_CRITERIA)
    # 12 m beside the route: the dot-product test passes every point, the end is 12 m away
    _drive(kit, test, [0.5 * k for k in range(202)], y=kit.EAST_Y + 12.0)
    assert test.percentage == pytest.approx(100.0)
    assert not test.completed


def test_jumping_ahead_is_credited_only_within_the_window(kit):
    test = RouteCompletionTest(RouteGeometry(kit.make_route(100.0)), LB1_CRITERIA)
    _drive(kit, test, [0.0, 50.0])  # one tick from x=0 to x=50
    assert test.index == 2 and test.percentage == pytest.approx(2.0)  # window [0, 0 + 2]
    _drive(kit, test, [50.0])
    assert test.index == 4 and test.percentage == pytest.approx(4.0)


def test_lb2_rounds_rc_to_two_digits(kit):
    route = kit.make_route(3.0)  # points at 0, 1, 2, 3
    lb1 = _drive(kit, RouteCompletionTest(RouteGeometry(route), LB1_CRITERIA), [0.0, 1.5])
    lb2 = _drive(kit, RouteCompletionTest(RouteGeometry(route), LB2_CRITERIA), [0.0, 1.5])
    assert lb1.percentage == pytest.approx(100.0 / 3.0)
    assert lb2.percentage == 33.33
