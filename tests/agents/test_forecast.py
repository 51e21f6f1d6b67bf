"""Tests of agents/forecast.py against analytic arcs and hand-made boxes."""

import math

import numpy as np
import pytest

from agents.forecast import (
    MAX_CURVATURE,
    box_corners,
    boxes,
    boxes_overlap,
    curvature_from_steer,
    curvature_from_yaw_rate,
    forecast_bicycle,
)


def test_constant_turn_matches_analytic_circle():
    # v = 5 m/s on a radius R = 20 m circle (left turn), starting at (0, 0) heading +x.
    v, R = 5.0, 20.0
    f = forecast_bicycle([0.0], [0.0], [0.0], [v], [1.0 / R], dt=0.1, steps=40)
    t = f.t
    theta = v * t / R
    # centre (0, R): x = R sin(theta), y = R (1 - cos(theta))
    np.testing.assert_allclose(f.x[0], R * np.sin(theta), atol=1e-9)
    np.testing.assert_allclose(f.y[0], R * (1 - np.cos(theta)), atol=1e-9)
    np.testing.assert_allclose(f.yaw[0], theta, atol=1e-12)
    # every point is on the circle
    np.testing.assert_allclose(np.hypot(f.x[0], f.y[0] - R), R, atol=1e-9)


def test_right_turn_from_rotated_start_and_straight_line():
    v, R, yaw0 = 4.0, 10.0, 0.9
    f = forecast_bicycle([2.0, 2.0], [1.0, 1.0], [yaw0, yaw0], [v, v], [-1.0 / R, 0.0],
                         dt=0.5, steps=6)
    # right turn: centre to the right of the heading
    cx, cy = 2.0 + R * math.sin(yaw0), 1.0 - R * math.cos(yaw0)
    np.testing.assert_allclose(np.hypot(f.x[0] - cx, f.y[0] - cy), R, atol=1e-9)
    np.testing.assert_allclose(f.yaw[0], yaw0 - v * f.t / R, atol=1e-12)
    # straight: x = x0 + v t cos(yaw0)
    np.testing.assert_allclose(f.x[1], 2.0 + v * f.t * math.cos(yaw0), atol=1e-12)
    np.testing.assert_allclose(f.y[1], 1.0 + v * f.t * math.sin(yaw0), atol=1e-12)


def test_braking_actor_stops_and_never_reverses():
    # 10 m/s at -4 m/s^2: stops after 2.5 s having covered 12.5 m
    f = forecast_bicycle([0.0], [0.0], [0.0], [10.0], [0.0], accel=-4.0, dt=0.5, steps=10)
    np.testing.assert_allclose(f.x[0, :4], 10 * f.t[:4] - 2 * f.t[:4] ** 2)
    np.testing.assert_allclose(f.x[0, 5:], 12.5)
    assert (f.speed >= 0).all() and f.speed[0, -1] == 0.0


def test_curvature_helpers():
    k = curvature_from_yaw_rate(np.array([10.0, 0.1, 2.0]), np.array([0.5, 1.0, 5.0]))
    np.testing.assert_allclose(k, [0.05, 0.0, MAX_CURVATURE])
    assert curvature_from_steer(math.atan(0.25), 2.5) == pytest.approx(0.1)


def test_box_corners_rotated():
    c = box_corners(boxes(1.0, 2.0, math.pi / 2, 4.0, 2.0))
    # heading +y: front-left corner is at (x - w/2, y + l/2)
    np.testing.assert_allclose(c[0], [0.0, 4.0], atol=1e-12)
    np.testing.assert_allclose(c[2], [2.0, 0.0], atol=1e-12)


def test_box_overlap_true_and_false_cases():
    a = boxes(0.0, 0.0, 0.0, 4.0, 2.0)
    cases = [
        (boxes(3.9, 0.0, 0.0, 4.0, 2.0), True),  # nose to tail, 0.1 m overlap
        (boxes(4.1, 0.0, 0.0, 4.0, 2.0), False),  # 0.1 m gap
        (boxes(0.0, 2.1, 0.0, 4.0, 2.0), False),  # side by side, 0.1 m gap
        (boxes(0.0, 0.0, 1.0, 4.0, 2.0), True),  # same centre, rotated
        # A diamond whose tip sits 0.2 m off a's corner region along the diagonal:
        # axis-aligned bounds overlap, but the boxes do not (SAT on b's axes).
        (boxes(2.0 + 1.2, 1.0 + 1.2, math.pi / 4, 2.0, 2.0), False),
        (boxes(2.0 + 0.6, 1.0 + 0.6, math.pi / 4, 2.0, 2.0), True),
        (boxes(0.0, 2.5, math.pi / 2, 4.0, 2.0), True),  # crossing T
    ]
    for b, want in cases:
        assert bool(boxes_overlap(a, b)) is want, b
        assert bool(boxes_overlap(b, a)) is want, b  # symmetric
    assert bool(boxes_overlap(a, boxes(4.1, 0.0, 0.0, 4.0, 2.0), margin=0.1))


def test_box_overlap_broadcasts():
    a = boxes(np.zeros((3, 1)), 0.0, 0.0, 4.0, 2.0)  # (3, 1, 5)
    b = boxes(np.array([1.0, 5.0]), 0.0, 0.0, 4.0, 2.0)  # (2, 5)
    out = boxes_overlap(a, b)
    assert out.shape == (3, 2)
    assert out[:, 0].all() and not out[:, 1].any()
