"""LiDAR ray casting against analytic answers (harness/sensors/lidar.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.sensors.lidar import LidarModel
from harness.sensors.scene import TownScene, build_scene
from harness.sensors.semantic import SemanticClass as S
from harness.sensors.specs import parse_sensor_spec
from harness.sensors.synthetic import CAR, PED, SyntheticMap, ego, empty_layers, state, street_map
from harness.sensors.weather import make_look
from harness.world.layout import Area

EMPTY = TownScene(SyntheticMap(empty_layers()))


def lidar(**kw):
    d = {"type": "sensor.lidar.ray_cast", "id": "lidar", "x": 0.0, "y": 0.0, "z": 2.4,
         "roll": 0.0, "pitch": 0.0, "yaw": 0.0}
    d.update(kw)
    return LidarModel(parse_sensor_spec(d))


def sweep(model, st, town=EMPTY, look=None, seed=0):
    return model.sweep(build_scene(st, town), look, np.random.default_rng(seed))


def box_surface_distance(p, cx, cy, yaw, length, width, height):
    """Distance of sensor-frame points (LiDAR at the ego origin, z 2.4, ego at the
    world origin facing +x) to the surface of a world box."""
    wx, wy, wz = p[:, 0], -p[:, 1], p[:, 2] + 2.4  # sensor y is right = world -y
    c, s = math.cos(yaw), math.sin(yaw)
    lx = c * (wx - cx) + s * (wy - cy)
    ly = -s * (wx - cx) + c * (wy - cy)
    q = np.stack([np.abs(lx) - length / 2, np.abs(ly) - width / 2, np.abs(wz - height / 2)
                  - height / 2], 1)
    outside = np.linalg.norm(np.maximum(q, 0), axis=1)
    inside = np.minimum(q.max(1), 0)
    return np.abs(outside + inside)


def test_ground_returns_at_h_over_tan_elevation():
    m = lidar()
    sw = sweep(m, state(ego(0, 0, 0)))
    p = sw.points
    assert p.dtype == np.float32 and p.shape[1] == 4
    r = np.hypot(p[:, 0], p[:, 1])
    elev = np.arctan2(p[:, 2], r)
    for e in m.elev[m.elev < 0]:
        sel = np.abs(elev - e) < 1e-4
        expect = 2.4 / math.tan(-e)
        if expect / math.cos(e) > 85.0:
            assert not sel.any()
            continue
        assert sel.sum() == m.n_cols  # one return per azimuth column
        assert np.allclose(r[sel], expect, rtol=1e-5)
        assert np.allclose(p[sel, 2], -2.4, atol=1e-4)
    assert (p[:, 2] < 0).all()  # no returns from upward lasers in an empty world


def test_box_appears_at_the_right_range():
    m = lidar()
    sw = sweep(m, state(ego(0, 0, 0), [(1, CAR, 15.0, 0.0, 0.0, 4.0, 2.0, 1.5)]))
    car = sw.labels == S.VEHICLE
    assert car.sum() > 50
    p = sw.points[car]
    # nearest point: the rear face x = 13, at the top edge z = 1.5 (sensor z = -0.9)
    nearest = np.linalg.norm(p[:, :3], axis=1).min()
    assert nearest == pytest.approx(math.hypot(13.0, 0.9), abs=0.05)
    assert p[:, 0].min() == pytest.approx(13.0, abs=1e-3)
    assert box_surface_distance(p, 15.0, 0.0, 0.0, 4.0, 2.0, 1.5).max() < 0.05


def test_rotated_box_points_lie_on_its_surface_including_the_top():
    m = lidar()
    pose = (9.0, 4.0, 0.7, 4.5, 1.9, 1.6)
    sw = sweep(m, state(ego(0, 0, 0), [(1, CAR, *pose)]))
    p = sw.points[sw.labels == S.VEHICLE]
    assert len(p) > 100
    assert box_surface_distance(p, *pose).max() < 0.05
    assert (np.abs(p[:, 2] + 2.4 - 1.6) < 1e-3).sum() > 10  # hits on the roof


def test_occluded_box_gets_no_points():
    m = lidar()
    truck = (1, CAR, 12.0, 0.0, 0.0, 8.0, 2.5, 3.5)  # taller than the sensor
    ped = (2, PED, 24.0, 0.0, 0.0, 0.6, 0.6, 1.8)
    sw = sweep(m, state(ego(0, 0, 0), [truck, ped]))
    assert (sw.labels == S.PEDESTRIAN).sum() == 0
    # nothing is returned from behind the truck along its azimuths
    az = np.degrees(np.arctan2(sw.points[:, 1], sw.points[:, 0]))
    behind = (np.abs(az) < 4.0) & (sw.points[:, 0] > 16.5)
    assert not behind.any()
    sw = sweep(m, state(ego(0, 0, 0), [ped]))
    assert (sw.labels == S.PEDESTRIAN).sum() > 5


def test_scan_covers_the_pointpillars_region():
    m = lidar()
    layers = empty_layers(buildings=(Area(np.array([[-9.0, -39.0], [69.0, -39.0], [69.0, 39.0],
                                                     [-9.0, 39.0]]), 20.0),))
    # the ego inside a closed courtyard: every azimuth hits the walls
    sw = sweep(m, state(ego(0, 0, 0)), TownScene(SyntheticMap(layers)))
    walls = sw.points[sw.labels == S.BUILDING]
    az = np.arctan2(walls[:, 1], walls[:, 0])
    assert len(np.unique(np.round(az / m.step).astype(int) % m.n_cols)) == m.n_cols
    assert walls[:, 0].max() == pytest.approx(69.0, abs=1e-3)
    assert walls[:, 0].min() == pytest.approx(-9.0, abs=1e-3)
    assert np.abs(walls[:, 1]).max() == pytest.approx(39.0, abs=1e-3)


def test_intensity_encodes_road_lane_marking_and_off_road():
    m = lidar()
    sw = sweep(m, state(ego(0, -1.75, 0)), TownScene(street_map()))
    i = sw.points[:, 3]
    d = np.linalg.norm(sw.points[:, :3], axis=1)
    refl = i / np.exp(-0.004 * d)  # undo the attenuation
    road = refl[sw.labels == S.ROAD]
    line = refl[sw.labels == S.ROAD_LINE]
    terrain = refl[sw.labels == S.TERRAIN]
    assert len(road) and len(line) and len(terrain)
    assert np.allclose(road, road[0], atol=1e-5) and line.min() > 3 * road.max()
    assert terrain.mean() > road.mean()


def test_weather_drops_points_and_adds_noise_deterministically():
    m = lidar()
    st = state(ego(0, 0, 0))
    dry = sweep(m, st, look=make_look("Clear", "Noon"))
    wet = sweep(m, st, look=make_look("HardRain", "Noon"))
    again = sweep(m, st, look=make_look("HardRain", "Noon"))
    soft = sweep(m, st, look=make_look("SoftRain", "Noon"))
    assert len(wet.points) < len(soft.points) < len(dry.points)
    assert 1 - len(wet.points) / len(dry.points) == pytest.approx(0.24, abs=0.02)
    assert np.array_equal(wet.points, again.points)
    r = np.hypot(wet.points[:, 0], wet.points[:, 1]) / np.cos(np.arctan2(
        wet.points[:, 2], np.hypot(wet.points[:, 0], wet.points[:, 1])))
    assert not np.allclose(wet.points[:, 2], -2.4, atol=1e-3)
    assert r.min() > 0
