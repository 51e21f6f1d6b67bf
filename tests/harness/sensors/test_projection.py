"""Frames and projection helpers (harness/sensors/projection.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.sensors.projection import (
    camera_from_ego,
    camera_from_sensor,
    carla_rotation,
    ego_to_world,
    focal_length,
    intrinsics,
    invert,
    points_to_pixels,
    project,
    sensor_to_ego,
    transform_points,
    world_to_ego,
)
from harness.sensors.specs import default_interactionnet_sensors, parse_sensor_specs


class Pose:
    def __init__(self, x=0.0, y=0.0, yaw=0.0):
        self.x, self.y, self.yaw = x, y, yaw


class Mount:
    def __init__(self, x=0.0, y=0.0, z=0.0, roll=0.0, pitch=0.0, yaw=0.0):
        self.x, self.y, self.z, self.roll, self.pitch, self.yaw = x, y, z, roll, pitch, yaw


def test_focal_length_is_carla_pinhole():
    assert focal_length(320, 120) == pytest.approx(320 / (2 * math.tan(math.radians(60))))
    k = intrinsics(320, 160, 90)
    assert k[0, 0] == pytest.approx(160.0) and k[1, 1] == pytest.approx(160.0)
    assert (k[0, 2], k[1, 2]) == (160.0, 80.0)


def test_carla_rotation_yaw_turns_right_and_pitch_up():
    r = carla_rotation(0, 0, 90)
    assert np.allclose(r @ [1, 0, 0], [0, 1, 0])  # forward -> right (y right)
    r = carla_rotation(0, 30, 0)
    assert np.allclose(r @ [1, 0, 0], [math.cos(math.radians(30)), 0, math.sin(math.radians(30))])
    r = carla_rotation(10, 20, 30)
    assert np.allclose(r @ r.T, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)


def test_ego_frame_has_y_to_the_right_of_the_heading():
    ego = Pose(10.0, 5.0, math.pi / 2)  # facing world +y (north)
    t = ego_to_world(ego)
    # 2 m ahead, 1 m right -> world (10 + 1, 5 + 2): right of north is east (+x)
    assert np.allclose(transform_points(t, np.array([[2.0, 1.0, 0.5]])), [[11.0, 7.0, 0.5]])
    back = transform_points(world_to_ego(ego), np.array([[11.0, 7.0, 0.5]]))
    assert np.allclose(back, [[2.0, 1.0, 0.5]])
    assert np.allclose(invert(t) @ t, np.eye(4))


def test_camera_optical_frame_from_ego():
    cam = Mount(x=1.3, z=2.3, yaw=0.0)
    p = transform_points(camera_from_ego(cam), np.array([[11.3, 1.0, 1.3]]))
    assert np.allclose(p, [[1.0, 1.0, 10.0]])  # right = +x_cv, below = +y_cv, depth 10
    cam_r = Mount(x=0, z=0, yaw=90.0)  # looking right
    p = transform_points(camera_from_ego(cam_r), np.array([[0.0, 5.0, 0.0]]))
    assert np.allclose(p, [[0.0, 0.0, 5.0]])


def test_lidar_point_ahead_projects_to_the_centre_of_the_front_camera():
    specs = {s.id: s for s in parse_sensor_specs(default_interactionnet_sensors())}
    lid, front = specs["lidar"], specs["rgb_front"]
    # a lidar point 20 m ahead at the camera's height (z_lidar = 2.3 - 2.4)
    pts = np.array([[20.0, 0.0, -0.1, 0.5]])
    pix, ok = points_to_pixels(pts, lid, front, 320, 160, 120)
    assert ok[0] and tuple(pix[0]) == (160, 80)
    # to the right at 60 deg: centre of the right camera, outside the front one
    d = 20.0
    pts = np.array([[d * math.cos(math.radians(60)), d * math.sin(math.radians(60)), -0.1, 0.0]])
    t = camera_from_sensor(specs["rgb_right"], lid)
    p_cv = transform_points(t, pts)
    uv, depth, valid = project(p_cv, intrinsics(320, 160, 120), 320, 160)
    assert valid[0] and depth[0] > 0
    # the right camera sits at x=1.3: its axis passes through (1.3, 0) + s (cos60, sin60)
    expect_u = 160 + focal_length(320, 120) * p_cv[0, 0] / p_cv[0, 2]
    assert uv[0, 0] == pytest.approx(expect_u)
    assert abs(uv[0, 0] - 160) < 10


def test_points_behind_the_camera_are_invalid():
    cam = Mount(x=1.3, z=2.3)
    pix, ok = points_to_pixels(np.array([[-5.0, 0.0, 0.0]]), Mount(z=2.4), cam, 320, 160, 120)
    assert not ok[0]
    assert sensor_to_ego(cam)[2, 3] == 2.3


def test_lidar_points_land_on_pixels_of_their_class_in_the_semantic_cameras():
    """PointPainting's premise: >95 % of the LiDAR points seen by a camera hit a
    pixel of the same class (street scene with cars, a pedestrian, buildings)."""
    from harness.sensors.rig import SensorRig
    from harness.sensors.synthetic import CAR, PED, ego, state, street_map

    decls = default_interactionnet_sensors()
    sems = [dict(d, type="sensor.camera.semantic_segmentation", id=d["id"].replace("rgb", "sem"))
            for d in decls[:3]]
    rig = SensorRig(sems + [decls[3]], street_map(), "Clear", "Noon", 0)
    st = state(ego(0.0, -1.75), [
        (1, CAR, 14.0, -1.75, 0.0, 4.5, 1.9, 1.5), (2, CAR, 22.0, 1.75, math.pi, 4.6, 2.0, 1.6),
        (3, CAR, 7.0, -5.25, 0.1, 4.8, 2.0, 1.5), (4, PED, 18.0, 8.5, 0.0, 0.5, 0.5, 1.8),
        (5, CAR, 47.0, 20.0, -math.pi / 2, 4.5, 1.9, 1.5),
        (6, CAR, -9.0, -1.75, 0.0, 4.5, 1.9, 1.5)])
    out = rig.render(st)
    sweep = rig.lidar_sweep("lidar")
    specs = {s.id: s for s in rig.specs}
    agree = total = 0
    classes_seen = set()
    for sid in ("sem_left", "sem_front", "sem_right"):
        sem = out[sid][1]
        pix, ok = points_to_pixels(sweep.points, specs["lidar"], specs[sid], 320, 160, 120)
        got = sem[pix[ok, 1], pix[ok, 0]]
        agree += int((got == sweep.labels[ok]).sum())
        total += int(ok.sum())
        classes_seen |= set(np.unique(sweep.labels[ok]).tolist())
    assert total > 5000
    assert {6, 7, 8, 10, 22} <= classes_seen  # line, road, sidewalk, vehicle, terrain
    assert agree / total > 0.95
