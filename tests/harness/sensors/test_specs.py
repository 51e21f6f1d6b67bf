"""Sensor declaration parsing and validation (harness/sensors/specs.py)."""

from __future__ import annotations

import pytest

from harness.sensors.specs import (
    LidarParams,
    SensorSpecError,
    SensorType,
    default_interactionnet_sensors,
    parse_sensor_spec,
    parse_sensor_specs,
)


def cam(**kw):
    d = {"type": "sensor.camera.rgb", "id": "cam", "x": 1.3, "y": 0.0, "z": 2.3, "roll": 0.0,
         "pitch": 0.0, "yaw": 0.0, "width": 320, "height": 160, "fov": 120}
    d.update(kw)
    return d


def test_interactionnet_rig_parses_to_exactly_the_declared_sensors():
    specs = parse_sensor_specs(default_interactionnet_sensors())
    assert [s.id for s in specs] == ["rgb_left", "rgb_front", "rgb_right", "lidar", "gps", "imu",
                                     "speed"]
    assert [s.yaw for s in specs[:3]] == [-60.0, 0.0, 60.0]
    assert all(s.camera.fov == 120.0 and (s.camera.width, s.camera.height) == (320, 160)
               for s in specs[:3])
    lid = specs[3]
    assert lid.type is SensorType.LIDAR and lid.z == 2.4
    assert (lid.lidar.channels, lid.lidar.upper_fov, lid.lidar.lower_fov, lid.lidar.range) == (
        64, 10.0, -30.0, 85.0)
    assert lid.period == pytest.approx(0.1)  # 10 Hz full sweeps
    assert lid.lidar.columns == round(600000 / (10 * 64))
    assert specs[6].period == pytest.approx(0.05)  # reading_frequency 20


def test_lidar_defaults_are_leaderboard_values():
    s = parse_sensor_spec({"type": "sensor.lidar.ray_cast", "id": "l", "x": 0, "y": 0, "z": 2.4,
                           "roll": 0, "pitch": 0, "yaw": 0})
    assert s.lidar == LidarParams()
    assert (s.lidar.points_per_second, s.lidar.rotation_frequency) == (600000.0, 10.0)


@pytest.mark.parametrize(
    "decl, words",
    [
        (cam(type="sensor.camera.fisheye"), ["'cam'", "unknown type"]),
        (cam(width=4097), ["'cam'", "width", "4096"]),
        (cam(height=0), ["'cam'", "height"]),
        (cam(x=2.5, z=2.0), ["'cam'", "3.0 m"]),
        (cam(fov=180), ["'cam'", "fov"]),
        (cam(fov="wide"), ["'cam'", "fov", "finite number"]),
        (cam(yaw=float("nan")), ["'cam'", "yaw"]),
        (cam(exposure=1.0), ["'cam'", "unknown key", "exposure"]),
        (cam(sensor_tick=-1), ["'cam'", "sensor_tick"]),
        ({"type": "sensor.camera.rgb", "x": 0}, ["missing or empty 'id'"]),
        ({"id": "a"}, ["'a'", "missing key 'type'"]),
        ({k: v for k, v in cam().items() if k != "pitch"}, ["'cam'", "missing key 'pitch'"]),
        ({k: v for k, v in cam().items() if k != "fov"}, ["'cam'", "missing key 'fov'"]),
        ({"type": "sensor.lidar.ray_cast", "id": "l", "x": 0, "y": 0, "z": 2, "roll": 0,
          "pitch": 5, "yaw": 0}, ["'l'", "level"]),
        ({"type": "sensor.lidar.ray_cast", "id": "l", "x": 0, "y": 0, "z": 2, "roll": 0,
          "pitch": 0, "yaw": 0, "upper_fov": -30, "lower_fov": 10}, ["'l'", "lower_fov"]),
        ({"type": "sensor.lidar.ray_cast", "id": "l", "x": 0, "y": 0, "z": 2, "roll": 0,
          "pitch": 0, "yaw": 0, "channels": 64.5}, ["'l'", "channels", "integer"]),
        ({"type": "sensor.speedometer", "id": "s", "reading_frequency": 0}, ["'s'", "reading"]),
        ({"type": "sensor.other.gnss", "id": "g", "x": 0, "y": 0, "z": 0, "roll": 0, "pitch": 0,
          "yaw": 0, "noise_lat_stddev": -1}, ["'g'", "noise_lat_stddev"]),
    ],
)
def test_invalid_declarations_name_the_sensor_and_the_problem(decl, words):
    with pytest.raises(SensorSpecError) as err:
        parse_sensor_spec(decl)
    for w in words:
        assert w in str(err.value)


def test_duplicate_ids_and_non_list_are_rejected():
    with pytest.raises(SensorSpecError, match="'cam': duplicate id"):
        parse_sensor_specs([cam(), cam(yaw=60)])
    with pytest.raises(SensorSpecError, match="list"):
        parse_sensor_specs(cam())


def test_speedometer_needs_no_pose_and_sensor_tick_sets_the_period():
    s = parse_sensor_spec({"type": "sensor.speedometer", "id": "speed"})
    assert (s.x, s.y, s.z, s.period) == (0.0, 0.0, 0.0, pytest.approx(0.05))
    assert parse_sensor_spec(cam(sensor_tick=0.1)).period == pytest.approx(0.1)
    lid = parse_sensor_spec({"type": "sensor.lidar.ray_cast", "id": "l", "x": 0, "y": 0, "z": 2,
                             "roll": 0, "pitch": 0, "yaw": 0, "rotation_frequency": 20})
    assert lid.period == pytest.approx(0.05)


def test_radius_limit_is_inclusive_at_3_m():
    assert parse_sensor_spec(cam(x=3.0, z=0.0)).x == 3.0
    with pytest.raises(SensorSpecError):
        parse_sensor_spec(cam(x=3.0, z=0.01))
