"""Tests of agents/controllers.py: windowed PID, steering sign, speed rules."""

import math

import numpy as np
import pytest

from agents.controllers import (
    AUTOPILOT_TURN,
    LateralConfig,
    LateralController,
    LongitudinalConfig,
    LongitudinalController,
    PIDController,
    PIDGains,
    aim_angle,
)


def test_windowed_pid_matches_hand_computation():
    pid = PIDController(PIDGains(kp=2.0, ki=1.0, kd=0.5, n=4))
    # window starts as four zeros
    assert pid.step(1.0) == pytest.approx(2.0 + 0.25 + 0.5)  # mean(0,0,0,1), diff 1
    assert pid.step(1.0) == pytest.approx(2.0 + 0.5 + 0.0)  # mean(0,0,1,1), diff 0
    assert pid.step(3.0) == pytest.approx(6.0 + 1.25 + 1.0)  # mean(0,1,1,3), diff 2
    pid.reset()
    assert pid.step(0.0) == 0.0


def test_pid_gains_reject_empty_window():
    with pytest.raises(ValueError):
        PIDGains(1.0, 0.0, 0.0, n=0)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5, math.pi])
def test_aim_angle_positive_to_the_right(yaw):
    ego = np.array([3.0, -1.0])
    fwd = np.array([math.cos(yaw), math.sin(yaw)])
    left = np.array([-math.sin(yaw), math.cos(yaw)])
    # right of the heading is -left in the CCW world frame
    assert aim_angle(ego, yaw, ego + 5 * fwd - 2 * left) == pytest.approx(math.atan2(2, 5))
    assert aim_angle(ego, yaw, ego + 5 * fwd + 2 * left) == pytest.approx(-math.atan2(2, 5))
    assert aim_angle(ego, yaw, ego + 5 * fwd) == pytest.approx(0.0, abs=1e-12)


def test_steer_sign_carla_convention():
    """A target to the right gives steer > 0; to the left steer < 0."""
    ego, yaw = np.zeros(2), math.pi / 2  # heading +y; right (CCW frame) is +x
    right = LateralController(LateralConfig(AUTOPILOT_TURN))
    left = LateralController(LateralConfig(AUTOPILOT_TURN))
    assert right.step(ego, yaw, 5.0, np.array([2.0, 8.0])) > 0.0
    assert left.step(ego, yaw, 5.0, np.array([-2.0, 8.0])) < 0.0


def test_steer_zero_when_standing_and_clipped():
    ctl = LateralController()
    assert ctl.step(np.zeros(2), 0.0, 0.0, np.array([0.0, -10.0])) == 0.0
    ctl = LateralController(LateralConfig(PIDGains(10.0, 0.0, 0.0, 1)))
    assert ctl.step(np.zeros(2), 0.0, 5.0, np.array([0.0, -10.0])) == 1.0  # 90 deg right


def test_longitudinal_rules():
    ctl = LongitudinalController(LongitudinalConfig())
    # below brake_speed: full brake, no throttle
    assert ctl.step(0.2, 3.0) == (0.0, 1.0)
    # over-speed beyond the ratio: TransFuser binary brake
    assert ctl.step(5.0, 5.6) == (0.0, 1.0)
    # under-speed: throttle from the clipped error, capped
    throttle, brake = ctl.step(8.0, 2.0)
    assert brake == 0.0 and 0.0 < throttle <= 0.75
    # proportional brake variant
    soft = LongitudinalController(LongitudinalConfig(brake_gain=0.5, min_brake=0.1))
    assert soft.step(5.0, 6.0) == (0.0, pytest.approx(0.5))
    assert soft.step(5.0, 5.6) == (0.0, pytest.approx(0.3))
    assert soft.step(5.0, 20.0) == (0.0, 1.0)


def test_longitudinal_throttle_matches_pid_of_clipped_delta():
    ctl = LongitudinalController(LongitudinalConfig(gains=PIDGains(5.0, 0.5, 1.0, 2)))
    # delta clipped to 0.25: 5*0.25 + 0.5*mean(0, .25) + 1*(.25-0) = 1.5625 -> cap 0.75
    assert ctl.step(10.0, 0.0) == (0.75, 0.0)
    ctl2 = LongitudinalController(LongitudinalConfig(gains=PIDGains(1.0, 0.0, 0.0, 1)))
    assert ctl2.step(5.0, 4.9)[0] == pytest.approx(0.1)
