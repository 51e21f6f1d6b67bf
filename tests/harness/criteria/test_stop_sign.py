"""RunningStopTest: stop areas, respected and run stops, LB1 vs LB2 (metrics spec §2.10).

The sign governs the eastbound approach lane ("a","b",0); its stop line is at the lane's
end (x = 100) and its stop area the 4 m before it (x 96 .. 100).
"""

import math

from harness.criteria.base import CodeVersion
from harness.criteria.stop_sign import RunningStopTest
from harness.world.layout import StopLine, StopSign
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA
from metrics.records import EventKind

LB1 = (LB1_CRITERIA, CodeVersion.LB1)
LB2 = (LB2_CRITERIA, CodeVersion.LB2)


def _town(kit):
    line = StopLine(kit.AB, (100.0, -3.5), (100.0, 0.0), 100.0)
    return kit.FakeTown(stop_signs=[StopSign(7, 1, (100.0, -5.0, 0.0), math.pi, (line,))])


def _profile(x_stop=None, wait_ticks=20, x0=60.0, x1=120.0):
    """(x, speed) samples: 10 m/s (0.5 m per tick), optionally a full stop at x_stop."""
    samples, x = [], x0
    while x <= x1 + 1e-9:
        samples.append((x, 10.0))
        if x_stop is not None and abs(x - x_stop) < 1e-9:
            samples += [(x, 0.0)] * wait_ticks
        x += 0.5
    return samples


def _run(kit, version, samples, town=None, test=None):
    town = town or _town(kit)
    test = test or RunningStopTest(town, *version)
    events = []
    for k, (x, v) in enumerate(samples):
        events += test.update(kit.make_tick(town, k / 20, x, speed=v))
    return events, test


def test_running_the_stop_is_an_infraction_in_both_profiles(kit):
    # LB1 fires when the ego centre reaches the stop line (x = 100): from there on its
    # look-ahead no longer overlaps the area (strict inside test). LB2's area is scaled
    # by 1.2 about its middle (98 +- 2.4 m), so it fires one tick later, at 100.5
    for version, x_event in ((LB1, 100.0), (LB2, 100.5)):
        events, _ = _run(kit, version, _profile())
        assert len(events) == 1
        e = events[0]
        assert e.kind is EventKind.STOP and e.other_id == 7
        assert e.location == (100.0, -5.0, 0.0)
        assert e.t == _profile().index((x_event, 10.0)) / 20


def test_stopping_in_the_stop_area_respects_it(kit):
    for version in (LB1, LB2):
        events, _ = _run(kit, version, _profile(x_stop=98.0))
        assert events == []


def test_lb1_counts_a_stop_anywhere_within_its_20_m_look_ahead(kit):
    # stopped at x = 85: 20 waypoints of 1 m reach the area, so LB1 already targets the
    # sign and the stop counts; LB2 (8 x 0.5 m, within 4 m) does not, and then it is run
    assert _run(kit, LB1, _profile(x_stop=85.0))[0] == []
    assert len(_run(kit, LB2, _profile(x_stop=85.0))[0]) == 1


def test_lb2_never_penalises_the_same_sign_twice_in_a_row(kit):
    town = _town(kit)
    for version, expected in ((LB1, 2), (LB2, 1)):
        test = RunningStopTest(town, *version)
        first, _ = _run(kit, version, _profile(), town, test)
        second, _ = _run(kit, version, _profile(), town, test)
        assert len(first) + len(second) == expected


def test_lb1_needs_the_ego_inside_the_area(kit):
    # targeted from x = 76, but the ego moves to the opposite lane at x = 90 and never
    # enters the stop area: no infraction in LB1
    town = _town(kit)
    test = RunningStopTest(town, *LB1)
    events = []
    for k in range(81):
        x = 60.0 + 0.5 * k
        y = kit.EAST_Y if x < 90.0 else kit.WEST_Y
        events += test.update(kit.make_tick(town, k / 20, x, y, speed=10.0))
    assert events == []
