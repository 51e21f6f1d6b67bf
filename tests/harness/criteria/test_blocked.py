"""AgentBlockedTest: below 0.1 m/s for more than 180 s of game time (spec §2.2)."""

from harness.criteria.blocked import AgentBlockedTest
from metrics.records import EventKind


def _first_event_tick(kit, speed_of_t, n):
    town, test = kit.FakeTown(), AgentBlockedTest()
    for k in range(n):
        events = test.update(kit.make_tick(town, k / 20, 5.0, speed=speed_of_t(k / 20)))
        if events:
            assert [e.kind for e in events] == [EventKind.VEHICLE_BLOCKED]
            return k
    return None


def test_blocked_after_more_than_180_s_standing(kit):
    # timer set at t = 0; t = 180.0 is not more than 180 s, t = 180.05 is
    assert _first_event_tick(kit, lambda t: 0.0, 4000) == 3601


def test_moving_resets_the_timer(kit):
    k = _first_event_tick(kit, lambda t: 0.1 if t == 100.0 else 0.05, 8000)
    assert k == 2000 + 3601  # 0.1 m/s is not below the threshold


def test_crawling_is_not_blocked(kit):
    assert _first_event_tick(kit, lambda t: 0.2, 4000) is None
