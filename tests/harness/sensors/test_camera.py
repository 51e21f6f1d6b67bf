"""Camera geometry against analytic answers (harness/sensors/camera.py)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from harness.sensors.camera import SKY_DEPTH_M, CameraModel
from harness.sensors.projection import camera_from_ego, intrinsics, project, transform_points
from harness.sensors.projection import world_to_ego as w2e
from harness.sensors.scene import TownScene, build_scene
from harness.sensors.semantic import SemanticClass as S
from harness.sensors.specs import parse_sensor_spec
from harness.sensors.synthetic import CAR, PED, SyntheticMap, ego, empty_layers, state
from harness.world.layout import Area


def camera(w=320, h=160, fov=90.0, **kw):
    d = {"type": "sensor.camera.semantic_segmentation", "id": "c", "x": 1.3, "y": 0.0, "z": 2.3,
         "roll": 0.0, "pitch": 0.0, "yaw": 0.0, "width": w, "height": h, "fov": fov}
    d.update(kw)
    return CameraModel(parse_sensor_spec(d))


def render(cam, st, town=None):
    town = town or TownScene(SyntheticMap(empty_layers()))
    r = cam.rasterize(build_scene(st, town))
    return cam.semantic(r), cam.depth(r)


def box_corners(x, y, yaw, length, width, height):
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for lx, ly in ((1, 1), (-1, 1), (-1, -1), (1, -1)):
        px = x + c * lx * length / 2 - s * ly * width / 2
        py = y + s * lx * length / 2 + c * ly * width / 2
        out += [(px, py, 0.0), (px, py, height)]
    return np.array(out)


@pytest.mark.parametrize("pose", [(15.0, 2.0, 0.3), (9.0, -3.0, -1.0), (25.0, 0.0, 0.0),
                                  (6.0, 4.0, 2.0)])
def test_box_silhouette_matches_projected_corners_within_1px(pose):
    cam = camera()
    e = ego(0.0, 0.0, 0.0)
    x, y, yaw = pose
    sem, _ = render(cam, state(e, [(1, CAR, x, y, yaw, 4.5, 1.9, 1.6)]))
    corners = box_corners(x, y, yaw, 4.5, 1.9, 1.6)
    p_cv = transform_points(camera_from_ego(cam.spec) @ w2e(e), corners)
    uv, _, _ = project(p_cv, cam.k, 320, 160)
    hull = cv2.convexHull(uv.astype(np.float32))
    mask = sem == S.VEHICLE
    assert mask.sum() > 20
    vv, uu = np.mgrid[0:160, 0:320]
    centres = np.stack([uu.ravel() + 0.5, vv.ravel() + 0.5], 1)
    dist = np.array([cv2.pointPolygonTest(hull, (float(a), float(b)), True) for a, b in centres])
    dist = dist.reshape(160, 320)
    assert (dist[mask] > -1.0).all(), "a vehicle pixel lies more than 1 px outside the hull"
    inside = (dist > 1.0) & (vv < 160) & (uu < 320)
    assert mask[inside].all(), "a pixel 1 px inside the hull is not drawn"
    for u, v in uv:
        if 0 <= u < 320 and 0 <= v < 160:
            j, i = int(u), int(v)
            near = mask[max(i - 1, 0): i + 2, max(j - 1, 0): j + 2]
            assert near.any(), f"corner ({u:.1f}, {v:.1f}) is not within 1 px of the silhouette"


def test_depth_is_metric_along_the_optical_axis():
    cam = camera()
    # a car squarely ahead: its rear face is a plane at ego x = 20 - 2.25 -> depth 17.75 - 1.3
    sem, depth = render(cam, state(ego(0, 0, 0), [(1, CAR, 20.0, 0.0, 0.0, 4.5, 1.9, 1.6)]))
    vehicle = sem == S.VEHICLE
    assert depth[vehicle].min() == pytest.approx(20 - 2.25 - 1.3, abs=1e-3)
    rows_face = depth[vehicle] < 16.46
    assert rows_face.sum() > 30
    # ground below the horizon: depth = h f / (v + 0.5 - cy) for a level camera
    f = cam.f
    for v in (100, 120, 159):
        expect = 2.3 * f / (v + 0.5 - 80.0)
        assert depth[v, 10] == pytest.approx(expect, rel=1e-5)
        assert sem[v, 10] == S.TERRAIN
    assert (depth[:80] == SKY_DEPTH_M).all() and (sem[:80] == S.SKY).all()


def test_occluded_box_gets_no_pixels():
    cam = camera()
    truck = (1, CAR, 15.0, 0.0, 0.0, 8.0, 2.5, 3.5)
    ped = (2, PED, 25.0, 0.0, 0.0, 0.5, 0.5, 1.8)
    sem, _ = render(cam, state(ego(0, 0, 0), [truck, ped]))
    assert (sem == S.PEDESTRIAN).sum() == 0
    sem, _ = render(cam, state(ego(0, 0, 0), [ped]))
    assert (sem == S.PEDESTRIAN).sum() > 10
    # and a pedestrian in front of the truck hides part of it
    sem, depth = render(cam, state(ego(0, 0, 0), [truck, (3, PED, 8.0, 0.0, 0.0, 0.5, 0.5, 1.8)]))
    assert depth[sem == S.PEDESTRIAN].max() < depth[sem == S.VEHICLE].min()


def test_faces_crossing_the_near_plane_are_clipped():
    """A long wall beside the car, reaching behind the 120 deg camera."""
    cam = camera(fov=120.0)
    e = ego(0, 0, 0)
    wall = Area(np.array([[-30.0, 3.0], [60.0, 3.0], [60.0, 6.0], [-30.0, 6.0]]), 4.0)
    layers = empty_layers(buildings=(wall,))
    sem, depth = render(cam, state(e), TownScene(SyntheticMap(layers)))
    bmask = sem == S.BUILDING
    assert bmask[:, :100].any()  # left part of the picture (world +y is left)
    # each building pixel's depth equals the wall plane's depth along its ray
    vv, uu = np.nonzero(bmask)
    xn = (uu + 0.5 - cam.k[0, 2]) / cam.f
    # plane: ego y = -3 (left) -> cv x = -3; depth = -3 / xn
    assert np.allclose(depth[vv, uu], -3.0 / xn, rtol=1e-4)


def test_camera_yaw_and_resolution_follow_the_declaration():
    left = camera(w=64, h=32, fov=120.0, yaw=-60.0)
    sem, _ = render(left, state(ego(0, 0, 0), [(1, CAR, 1.3 + 10 * 0.5, 10 * 0.866, 0.0, 2, 2, 2)]))
    assert sem.shape == (32, 64)
    cols = np.nonzero(sem == S.VEHICLE)[1]
    assert abs(cols.mean() - 32) < 4  # the car is on the left camera's axis
    assert intrinsics(64, 32, 120)[0, 0] == pytest.approx(left.f)


def test_batched_small_faces_match_the_per_face_path(monkeypatch):
    """Faces up to SMALL_FACE_PX pixels go through the vectorised path; it must agree
    with the cv2.fillConvexPoly path to within a pixel's edge, with identical depths."""
    import harness.sensors.camera as camera_mod
    from harness.sensors.synthetic import street_map

    cam = camera(fov=120.0)
    town = TownScene(street_map())
    rows = [(k, CAR, 20.0 + 9 * k, (-1) ** k * 2.0, 0.4 * k, 4.5, 1.9, 1.5) for k in range(1, 9)]
    rows.append((20, PED, 30.0, 6.0, 0.0, 0.5, 0.5, 1.8))
    st = state(ego(0, -1.75, 0), rows)
    r_batch = cam.rasterize(build_scene(st, town))
    monkeypatch.setattr(camera_mod, "SMALL_FACE_PX", 0)
    r_loop = cam.rasterize(build_scene(st, town))
    a, b = cam.semantic(r_batch), cam.semantic(r_loop)
    for cls in (S.VEHICLE, S.PEDESTRIAN, S.TRAFFIC_SIGN, S.POLE, S.TRAFFIC_LIGHT):
        ma, mb = (a == cls).astype(np.uint8), (b == cls).astype(np.uint8)
        assert ma.sum() > 0 or cls in (S.TRAFFIC_LIGHT,)
        grow = np.ones((3, 3), np.uint8)
        assert (ma <= cv2.dilate(mb, grow)).all() and (mb <= cv2.dilate(ma, grow)).all(), cls
    both = (r_batch.face >= 0) & (r_batch.face == r_loop.face)
    assert both.sum() > 100
    assert np.allclose(r_batch.inv_depth[both], r_loop.inv_depth[both], rtol=1e-5)
