"""IMU on a scripted motion (harness/sensors/imu.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.sensors.imu import GRAVITY, compass, read_imu
from harness.sensors.specs import parse_sensor_spec
from harness.sensors.synthetic import ego


def imu(**kw):
    d = dict(type="sensor.other.imu", id="imu", x=0, y=0, z=2.4, roll=0, pitch=0, yaw=0)
    d.update(kw)
    return parse_sensor_spec(d)


def test_at_rest_reads_gravity_on_z():
    out = read_imu(imu(), ego(yaw=0.0))
    assert out.shape == (7,)
    assert np.allclose(out[:6], [0, 0, GRAVITY, 0, 0, 0])
    assert out[6] == pytest.approx(math.pi / 2)  # facing east


def test_left_circle_at_constant_speed():
    """v = 10 m/s on a left (CCW) circle of radius 50 m: a_lat = v^2 / r = 2 m/s^2,
    yaw rate = v / r = 0.2 rad/s; CARLA's frame reads them as -y and -z."""
    v, r = 10.0, 50.0
    for k in range(8):
        yaw = k * math.pi / 4
        e = ego(x=r * math.sin(yaw), y=r * (1 - math.cos(yaw)), yaw=yaw, speed=v,
                yaw_rate=v / r, lateral_acceleration=v * v / r)
        out = read_imu(imu(), e)
        assert out[:6] == pytest.approx([0.0, -2.0, GRAVITY, 0.0, 0.0, -0.2])
        assert out[6] == pytest.approx(compass(yaw))


def test_braking_and_a_sideways_sensor():
    e = ego(yaw=0.0, acceleration=-3.0)
    assert read_imu(imu(), e)[0] == pytest.approx(-3.0)
    side = read_imu(imu(yaw=90.0), e)  # looking right: its y axis points backwards
    assert side[1] == pytest.approx(3.0) and side[0] == pytest.approx(0.0, abs=1e-12)
    assert side[6] == pytest.approx(math.pi)  # facing east, the sensor looks south


@pytest.mark.parametrize("yaw, expect", [(math.pi / 2, 0.0), (0.0, math.pi / 2),
                                         (-math.pi / 2, math.pi), (math.pi, 1.5 * math.pi)])
def test_compass_is_clockwise_from_north(yaw, expect):
    assert compass(yaw) == pytest.approx(expect)


def test_noise_is_seeded():
    noisy = imu(noise_accel_stddev_x=0.5, noise_gyro_bias_z=0.01)
    a = read_imu(noisy, ego(), np.random.default_rng(4))
    b = read_imu(noisy, ego(), np.random.default_rng(4))
    assert np.array_equal(a, b) and a[0] != 0.0 and a[5] == pytest.approx(0.01)
