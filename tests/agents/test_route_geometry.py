"""Tests of agents/route_geometry.py on hand-made routes."""

import math

import numpy as np
import pytest

from agents.route_geometry import LateralOffset, RouteGeometry, RouteTracker, path_poses
from harness.world.layout import DenseRoute


def _arc(radius=10.0, n=40):
    th = np.arange(n) / radius  # 1 m spacing along the arc
    pts = np.stack([radius * np.sin(th), radius * (1 - np.cos(th))], -1)
    return DenseRoute(pts, th, np.full(n, 4), tuple(("a", "b", 0) for _ in range(n)),
                      float(n - 1))


def _straight(n):
    pts = np.stack([np.arange(n, dtype=float), np.zeros(n)], -1)
    return DenseRoute(pts, np.zeros(n), np.full(n, 4), tuple(("a", "b", 0) for _ in range(n)),
                      float(n - 1))


def test_arc_length_and_curvature_of_a_circle():
    g = RouteGeometry.from_dense(_arc(10.0))
    chord = 2 * 10.0 * math.sin(0.05)  # spacing of 1 m of arc
    np.testing.assert_allclose(np.diff(g.s), chord, rtol=1e-9)
    np.testing.assert_allclose(g.curvature[3:-3], 0.1 / chord, rtol=1e-3)


def test_pose_at_interpolates_and_extrapolates():
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    g = RouteGeometry.from_dense(DenseRoute(pts, np.zeros(3), np.full(3, 4), ((),) * 3, 2.0))
    x, y, yaw = g.pose_at(np.array([0.5, 1.75, 3.0, -1.0]))
    np.testing.assert_allclose(x, [0.5, 1.75, 3.0, -1.0])
    np.testing.assert_allclose(y, 0.0)


def test_project_signed_lateral_left_positive():
    g = RouteGeometry.from_dense(_straight(20))  # straight along +x
    s, lat, dist = g.project(np.array([[5.3, 2.0], [7.0, -1.5]]), 0, 19)
    np.testing.assert_allclose(s, [5.3, 7.0], atol=1e-6)
    np.testing.assert_allclose(lat, [2.0, -1.5], atol=1e-6)
    np.testing.assert_allclose(dist, [2.0, 1.5], atol=1e-6)


def test_tracker_follows_and_extends_past_the_end():
    g = RouteGeometry.from_dense(_straight(20))
    tr = RouteTracker(g)
    assert tr.update(np.array([3.2, 0.4])) == pytest.approx(3.2, abs=1e-6)
    assert tr.update(np.array([10.5, -0.2])) == pytest.approx(10.5, abs=1e-6)
    assert tr.update(np.array([21.0, 0.0])) == pytest.approx(21.0, abs=1e-6)


def test_lateral_offset_profile_and_path():
    off = LateralOffset(10.0, 20.0, 30.0, 40.0, 3.5)
    v = off.at(np.array([0.0, 10.0, 15.0, 20.0, 25.0, 35.0, 40.0, 50.0]))
    np.testing.assert_allclose(v, [0, 0, 1.75, 3.5, 3.5, 1.75, 0, 0], atol=1e-12)
    g = RouteGeometry.from_dense(_straight(60))
    x, y, yaw = path_poses(g, np.array([25.0, 15.0]), off)
    np.testing.assert_allclose(y, [3.5, 1.75], atol=1e-6)
    assert yaw[1] > 0.0  # heading left while shifting left
    with pytest.raises(ValueError):
        LateralOffset(10.0, 5.0, 30.0, 40.0, 1.0)
