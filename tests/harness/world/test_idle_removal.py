"""CARLA's stuck-vehicle removal (world v4) against hand-worked clocks: 90 s idle, 180 s at
a light, the longest-idle car only, one removal per 10 s, scenario cars spared."""

from types import SimpleNamespace

import pytest

from harness.world.idle_removal import CARLA_TM, IdleRemoval, at_light

DT = 0.25  # exact in binary, so the hand-worked times are exact


def _car(i, speed=0.0, scripted=False, light=False):
    return SimpleNamespace(id=i, speed=speed, scripted=scripted, light=light)


def _run(removal, cars, t0, t1):
    """Tick from ``t0`` to ``t1`` s (inclusive, every ``DT``); returns the removals made, and drops
    removed cars from ``cars`` as the world does."""
    out = []
    for k in range(round(t0 / DT), round(t1 / DT) + 1):
        t = k * DT
        gone = removal.update(t, cars, lambda c: c.light)
        if gone is not None:
            out.append((t, gone))
            cars[:] = [c for c in cars if c.id != gone]
            removal.forget([gone])
    return out


def test_carla_values():
    assert (CARLA_TM.stopped_speed, CARLA_TM.blocked_s, CARLA_TM.at_light_blocked_s,
            CARLA_TM.between_removals_s) == (0.8, 90.0, 180.0, 10.0)


def test_a_car_idle_90_s_is_removed_and_moving_resets_the_clock():
    r = IdleRemoval()
    a, b = _car(1), _car(2, speed=0.81)  # b is moving, just over the threshold
    cars = [a, b]
    assert _run(r, cars, DT, 90.0) == []
    assert _run(r, cars, 90.25, 90.25) == [(90.25, 1)]  # idle since its first tick, 0.25 s
    b.speed = 0.8  # at the threshold it is idle: its clock stays at its last move, 90.25
    assert _run(r, cars, 90.5, 180.0) == []
    assert _run(r, cars, 180.25, 181.0) == [(180.25, 2)]


def test_at_a_light_a_car_waits_180_s_and_holds_back_the_others():
    r = IdleRemoval()
    at = _car(1, light=True)
    cars = [at]
    assert _run(r, cars, DT, 50.0) == []
    other = _car(2)  # idle from 50.25 s; the car at the light stays the longest idle
    cars.append(other)
    # ALSM tests only the longest-idle car: nothing goes at 140.25 s, when `other` has 90 s.
    assert _run(r, cars, 50.25, 180.0) == []
    assert _run(r, cars, 180.25, 191.0) == [(180.25, 1), (190.5, 2)]  # over 10 s apart


def test_one_removal_per_10_s_and_scenario_cars_stay():
    r = IdleRemoval()
    cars = [_car(1), _car(2), _car(3, scripted=True)]
    gone = _run(r, cars, DT, 200.0)
    assert gone == [(90.25, 1), (100.5, 2)]
    assert [c.id for c in cars] == [3]


def test_the_first_of_equally_idle_cars_goes_first():
    r = IdleRemoval()
    cars = [_car(7), _car(3)]
    assert _run(r, cars, DT, 90.25) == [(90.25, 7)]


@pytest.mark.parametrize("gap, expected", [(5.2, False), (4.9, True), (0.0, True),
                                           (-0.4, True), (-0.6, False)])
def test_at_light_is_the_front_near_a_signalised_line(gap, expected):
    from harness.world.junctions import StopKind, StopRule

    light = StopRule(StopKind.LIGHT, 5, 9, 0, stop_s=50.0)
    info = SimpleNamespace(stop=light, junction_id=None, entry_s=50.0)
    graph = SimpleNamespace(info=lambda li: info)
    car = SimpleNamespace(lane_index=("a", "b", 0), s=50.0 - gap - 2.4, LENGTH=4.8)
    assert at_light(graph, car) is expected
    sign = SimpleNamespace(stop=StopRule(StopKind.STOP_SIGN, 5, 9, -1, stop_s=50.0),
                           junction_id=None, entry_s=50.0)
    assert not at_light(SimpleNamespace(info=lambda li: sign), car)
