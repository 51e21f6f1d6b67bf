"""RouteTimeout: LB1 fixed budget and LB2 speed-limit budget (spec §2.3)."""

from harness.criteria.base import RouteGeometry
from harness.criteria.timeout import RouteTimeout
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA
from metrics.records import EventKind


def _timeout_tick(kit, test, x_of_k, n):
    town = kit.FakeTown()
    for k in range(n):
        events = test.update(kit.make_tick(town, k / 20, x_of_k(k)))
        if events:
            assert [e.kind for e in events] == [EventKind.ROUTE_TIMEOUT]
            return k
    return None


def test_lb1_budget_is_int_of_0_8_s_per_m_plus_5_s(kit):
    route = kit.make_route(123.4)  # int(0.8 * 123.4 + 5) = int(103.72) = 103 s
    test = RouteTimeout(RouteGeometry(route), route.length_m, None, LB1_CRITERIA)
    assert test.budget_s == 103.0
    assert _timeout_tick(kit, test, lambda k: 1.0, 3000) == 2061  # first t > 103: 103.05


def test_lb2_budget_grows_with_progress_at_the_speed_limit(kit):
    # 300 s, plus 1 m / (10 m/s * 10 %) = 1 s per metre passed: 50 m -> 350 s
    route = kit.make_route(100.0)
    test = RouteTimeout(RouteGeometry(route), route.length_m, kit.FakeTown(), LB2_CRITERIA)
    k = _timeout_tick(kit, test, lambda k: min(0.5 * k, 50.5), 8000)
    assert test.budget_s == 350.0
    assert k == 7001  # first t > 350: 350.05
