"""Ego control mapping: limits against hand-worked values, and invalid control rejection."""

import math

import numpy as np
import pytest

from harness.world.config import EgoParams
from harness.world.control import InvalidControlError, VehicleControl
from harness.world.ego import EgoVehicle, longitudinal_accel, steer_target

P = EgoParams()
DT = 0.05


def test_throttle_limits_traction_then_power():
    assert longitudinal_accel(P, 1.0, 0.0, False, 0.0) == pytest.approx(3.5)
    # 20 m/s: power limit 40/20 = 2.0, drag 2.6e-4 * 400 = 0.104, rolling 0.15
    assert longitudinal_accel(P, 1.0, 0.0, False, 20.0) == pytest.approx(2.0 - 0.104 - 0.15)
    assert longitudinal_accel(P, 0.5, 0.0, False, 5.0) == pytest.approx(
        0.5 * 3.5 - 2.6e-4 * 25 - 0.15 - 0.5 * 0.3)


def test_brake_and_hand_brake_deceleration():
    # 10 m/s: -8 - drag 0.026 - rolling 0.15 - engine braking 0.3
    assert longitudinal_accel(P, 0.0, 1.0, False, 10.0) == pytest.approx(-8.476)
    assert longitudinal_accel(P, 0.0, 0.0, True, 10.0) == pytest.approx(-8.476)
    assert longitudinal_accel(P, 0.0, 0.25, False, 0.0) == pytest.approx(-2.0)


def test_full_braking_stops_without_reversing():
    ego = EgoVehicle(P, 0.0, 0.0, 0.0, speed=10.0)
    for _ in range(100):
        ego.apply(VehicleControl(brake=1.0), DT)
        assert ego.speed >= 0.0
    assert ego.speed == 0.0
    x_stop = ego.x
    # stopping distance close to v^2 / (2 * 8.476) = 5.9 m
    assert 5.5 < x_stop < 6.3
    for _ in range(40):
        ego.apply(VehicleControl(brake=1.0), DT)
    assert ego.x == x_stop and ego.speed == 0.0


def test_steer_right_is_clockwise_with_rate_limit():
    assert steer_target(P, 1.0) == pytest.approx(-math.radians(35.0))
    ego = EgoVehicle(P, 0.0, 0.0, 0.0, speed=5.0)
    ego.apply(VehicleControl(throttle=0.0, steer=1.0), DT)
    assert ego.steer_angle == pytest.approx(-math.radians(70.0) * DT)
    for _ in range(20):
        ego.apply(VehicleControl(throttle=0.3, steer=1.0), DT)
    assert ego.steer_angle == pytest.approx(-math.radians(35.0))
    assert ego.yaw_rate < 0.0 and ego.yaw < 0.0


def test_yaw_rate_matches_bicycle_formula():
    ego = EgoVehicle(P, 0.0, 0.0, 0.0, speed=0.0)
    for _ in range(40):  # reach full lock while standing
        ego.apply(VehicleControl(steer=-1.0), DT)
    ego.speed = 4.0
    ego.apply(VehicleControl(throttle=0.0, steer=-1.0), DT)
    v = 0.5 * (4.0 + ego.speed)
    beta = math.atan(0.5 * math.tan(math.radians(35.0)))
    assert ego.yaw_rate == pytest.approx(2.0 * v * math.sin(beta) / 2.9)


def test_top_speed_is_where_power_meets_resistance():
    roots = np.roots([2.6e-4, 0.0, 0.15, -40.0])
    v_top = float(max(r.real for r in roots if abs(r.imag) < 1e-9))
    ego = EgoVehicle(P, 0.0, 0.0, 0.0)
    for _ in range(int(240 / DT)):
        ego.apply(VehicleControl(throttle=1.0), DT)
    assert ego.speed == pytest.approx(v_top, rel=0.01)
    assert 45.0 < v_top < 55.0


@pytest.mark.parametrize("bad", [
    VehicleControl(throttle=float("nan")),
    VehicleControl(steer=float("inf")),
    VehicleControl(throttle=1.5),
    VehicleControl(steer=-1.01),
    VehicleControl(brake=-0.1),
])
def test_invalid_control_is_rejected_and_state_untouched(bad):
    ego = EgoVehicle(P, 1.0, 2.0, 0.3, speed=3.0)
    before = (ego.x, ego.y, ego.yaw, ego.speed, ego.steer_angle)
    with pytest.raises(InvalidControlError):
        ego.apply(bad, DT)
    assert (ego.x, ego.y, ego.yaw, ego.speed, ego.steer_angle) == before
