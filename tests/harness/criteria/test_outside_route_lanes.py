"""OutsideRouteLanesTest: off-lane and wrong-direction share of the route (spec §2.6).

Route: 60 m eastbound on ("a","b",0). The ego drives x = 0 .. 60.5 at 0.5 m per tick;
point i is passed at x = i + 0.5, adding segment (i-1, i) with the flags of that tick.
Leaving the lane for 20 <= x < 30 flags the segments of points 20 .. 29: 10 m of 60 m.
"""

import math

import pytest

from harness.criteria.base import CodeVersion, RouteGeometry
from harness.criteria.outside_route_lanes import OutsideRouteLanesTest
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA
from metrics.records import EventKind

LB1 = (LB1_CRITERIA, CodeVersion.LB1)
LB2 = (LB2_CRITERIA, CodeVersion.LB2)
XS = [0.5 * k for k in range(122)]  # 0 .. 60.5


def _run(kit, version, y_of_x, yaw=0.0):
    town = kit.FakeTown()
    test = OutsideRouteLanesTest(RouteGeometry(kit.make_route(60.0)), town, *version)
    for k, x in enumerate(XS):
        assert test.update(kit.make_tick(town, k / 20, x, y_of_x(x), yaw=yaw)) == []
    return test, test.finish(kit.make_tick(town, len(XS) / 20, XS[-1]))


def _offset(kit, dy):
    return lambda x: kit.EAST_Y + (dy if 20.0 <= x < 30.0 else 0.0)


@pytest.mark.parametrize("version", [LB1, LB2])
def test_off_lane_3_5_m_is_counted_in_both_profiles(kit, version):
    test, events = _run(kit, version, _offset(kit, -3.5))  # > 1.75 + 1.3 and > 1.75 + 0.5
    assert test.total_distance == pytest.approx(60.0)
    assert test.wrong_distance == pytest.approx(10.0)
    assert len(events) == 1
    e = events[0]
    assert e.kind is EventKind.OUTSIDE_ROUTE_LANES
    assert e.value == pytest.approx(100.0 * 10.0 / 60.0)  # 16.667 %
    assert dict(e.detail)["distance"] == pytest.approx(10.0)


def test_off_lane_2_5_m_counts_only_under_lb2(kit):
    # 2.5 m from the lane centre: within 1.75 + 1.3 = 3.05 m (LB1), beyond 1.75 + 0.5 (LB2)
    lb1, lb1_events = _run(kit, LB1, _offset(kit, -2.5))
    lb2, lb2_events = _run(kit, LB2, _offset(kit, -2.5))
    assert lb1.wrong_distance == 0.0 and lb1_events == []
    assert lb2.percentage == pytest.approx(100.0 / 6.0)
    assert [e.value for e in lb2_events] == [pytest.approx(100.0 / 6.0)]


@pytest.mark.parametrize("version", [LB1, LB2])
def test_wrong_direction_driving_is_counted(kit, version):
    # into the westbound lane for 20 <= x < 30, still heading east: the lane heading
    # jumps by 180 degrees (on), then back (off); on-lane there, so only the direction
    test, events = _run(kit, version, lambda x: kit.WEST_Y if 20.0 <= x < 30.0 else kit.EAST_Y)
    assert test.wrong_distance == pytest.approx(10.0)
    assert [e.value for e in events] == [pytest.approx(100.0 / 6.0)]


@pytest.mark.parametrize("version", [LB1, LB2])
def test_clean_driving_emits_nothing(kit, version):
    test, events = _run(kit, version, lambda x: kit.EAST_Y + 1.0)
    assert test.percentage == 0.0 and events == []


def test_wrong_direction_is_off_in_junctions(kit):
    town = kit.FakeTown()
    test = OutsideRouteLanesTest(RouteGeometry(kit.make_route(120.0)), town)
    # on the westbound side heading east: wrong before the junction, not inside it
    test.update(kit.make_tick(town, 0.0, 95.0, kit.EAST_Y))
    test.update(kit.make_tick(town, 0.05, 96.0, kit.WEST_Y))
    assert test.wrong_lane
    test.update(kit.make_tick(town, 0.1, 105.0, kit.WEST_Y))
    assert not test.wrong_lane
    # leaving the junction on the westbound lane, yaw 180 degrees off the lane: wrong
    test.update(kit.make_tick(town, 0.15, 112.0, kit.WEST_Y, yaw=0.0))
    assert test.wrong_lane
    # ... and aligned with it (yaw pi) it is not
    test2 = OutsideRouteLanesTest(RouteGeometry(kit.make_route(120.0)), town)
    test2.update(kit.make_tick(town, 0.0, 105.0, kit.WEST_Y, yaw=math.pi))
    test2.update(kit.make_tick(town, 0.05, 112.0, kit.WEST_Y, yaw=math.pi))
    assert not test2.wrong_lane
