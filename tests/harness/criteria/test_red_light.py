"""RunningRedLightTest: tail segment across the stop line while red (metrics spec §2.9)."""

import math

import pytest

from harness.criteria.red_light import RunningRedLightTest, segments_intersect
from harness.world.layout import LightState, StopLine, TrafficLight
from metrics.profiles import LB1_CRITERIA, LB2_CRITERIA
from metrics.records import EventKind


def _light(kit, light_id, lane, s, x):
    line = StopLine(lane, (x, -3.5), (x, 0.0), s)
    return TrafficLight(light_id, 1, (x, -5.0, 5.0), math.pi, (line,), 0)


def _drive(kit, test, town, xs, lights, y=None, yaw=0.0, t0=0.0):
    y = kit.EAST_Y if y is None else y
    events = []
    for k, x in enumerate(xs):
        state_lights = lights(x) if callable(lights) else lights
        tick = kit.make_tick(town, t0 + k / 20, x, y, yaw=yaw, lights=state_lights)
        events += test.update(tick)
    return events


EAST = [80.0 + 0.5 * k for k in range(81)]  # x = 80 .. 120, 10 m/s


def test_crossing_on_red_is_one_event_when_the_tail_crosses(kit):
    town = kit.FakeTown(traffic_lights=[_light(kit, 5, kit.AB, 100.0, 100.0)])
    test = RunningRedLightTest(town, LB1_CRITERIA)
    events = _drive(kit, test, town, EAST, {5: LightState.RED})
    assert len(events) == 1
    e = events[0]
    assert e.kind is EventKind.RED_LIGHT and e.other_id == 5
    assert e.location == (100.0, -5.0, 5.0)  # the light, as in CARLA
    # extent.x = 2.45: tail close 1.96 m, tail far 3.45 m behind the centre; the first
    # centre position (0.5 m steps) whose tail segment contains x=100 is 102.0
    assert e.t == pytest.approx(EAST.index(102.0) / 20)


def test_no_event_on_green_or_when_it_turns_red_behind(kit):
    town = kit.FakeTown(traffic_lights=[_light(kit, 5, kit.AB, 100.0, 100.0)])
    assert _drive(kit, RunningRedLightTest(town), town, EAST, {5: LightState.GREEN}) == []
    assert _drive(kit, RunningRedLightTest(town), town, EAST, {5: LightState.YELLOW}) == []

    def red_after_passing(x):
        return {5: LightState.RED if x > 103.5 else LightState.GREEN}

    assert _drive(kit, RunningRedLightTest(town), town, EAST, red_after_passing) == []


def test_driving_against_the_lane_is_not_a_red_light(kit):
    town = kit.FakeTown(traffic_lights=[_light(kit, 5, kit.AB, 100.0, 100.0)])
    west = [120.0 - 0.5 * k for k in range(81)]
    events = _drive(kit, RunningRedLightTest(town), town, west, {5: LightState.RED},
                    yaw=math.pi)
    assert events == []


def test_the_same_light_is_never_counted_twice_in_a_row(kit):
    lights = [_light(kit, 5, kit.AB, 100.0, 100.0), _light(kit, 6, kit.CD, 100.0, 210.0)]
    town = kit.FakeTown(traffic_lights=lights)
    red = {5: LightState.RED, 6: LightState.RED}
    test = RunningRedLightTest(town)
    assert len(_drive(kit, test, town, EAST, red)) == 1
    assert len(_drive(kit, test, town, EAST, red)) == 0  # light 5 again: not counted
    both = [80.0 + 0.5 * k for k in range(301)]  # x = 80 .. 230: light 5, then light 6
    assert [e.other_id for e in _drive(kit, test, town, both, red)] == [6]
    assert [e.other_id for e in _drive(kit, test, town, both, red)] == [5, 6]


@pytest.mark.parametrize("thresholds, expected", [(LB1_CRITERIA, 0), (LB2_CRITERIA, 1)])
def test_stop_line_spans_0_4_lane_widths_in_lb1_and_0_6_in_lb2(kit, thresholds, expected):
    # 1.6 m left of the lane centre: outside +-0.4 * 3.5 = 1.4 m, inside +-0.6 * 3.5 = 2.1 m
    town = kit.FakeTown(traffic_lights=[_light(kit, 5, kit.AB, 100.0, 100.0)])
    events = _drive(kit, RunningRedLightTest(town, thresholds), town, EAST,
                    {5: LightState.RED}, y=kit.EAST_Y + 1.6)
    assert len(events) == expected


def test_segments_intersect():
    assert segments_intersect((0, 0), (2, 0), (1, -1), (1, 1))
    assert segments_intersect((0, 0), (1, 0), (1, -1), (1, 1))  # touching counts
    assert not segments_intersect((0, 0), (0.9, 0), (1, -1), (1, 1))
    assert not segments_intersect((0, 2), (2, 2), (1, -1), (1, 1))
    assert segments_intersect((0, 0), (2, 0), (1, 0), (3, 0))  # collinear overlap
