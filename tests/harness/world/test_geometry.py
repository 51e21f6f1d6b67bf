"""2-D geometry helpers against hand-worked answers."""

import math

import numpy as np
import pytest

from harness.world import geometry as g


def test_wrap_angle():
    assert g.wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert g.wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)
    assert np.allclose(g.wrap_angle(np.array([0.0, 2 * math.pi + 0.1])), [0.0, 0.1])


def test_obb_corners_rotated_box():
    c = g.obb_corners(1.0, 2.0, math.pi / 2, 4.0, 2.0)
    # facing +y: front-right corner is at x + 1, y + 2
    assert np.allclose(c[0], [2.0, 4.0])
    assert np.allclose(c[1], [0.0, 4.0])
    assert g.polygon_area(c) == pytest.approx(8.0)  # CCW order, positive


def test_point_in_polygon_and_vectorised_agree():
    sq = np.array([[0, 0], [2, 0], [2, 2], [0, 2]], float)
    assert g.point_in_polygon((1, 1), sq) and not g.point_in_polygon((3, 1), sq)
    pts = np.array([[1, 1], [3, 1], [1.9, 0.1], [-0.1, 1]])
    assert g.points_in_polygon(pts, sq).tolist() == [True, False, True, False]


def test_segments_intersect():
    assert g.segments_intersect((0, 0), (2, 2), (0, 2), (2, 0))
    assert not g.segments_intersect((0, 0), (1, 0), (0, 1), (1, 1))
    assert g.segments_intersect((0, 0), (2, 0), (2, 0), (3, 1))  # touching end
    assert not g.segments_intersect((0, 0), (1, 0), (2, 0), (3, 0))  # collinear, apart


def test_line_intersection_and_overlap():
    t, k = g.line_intersection(np.array([0.0, 0]), np.array([1.0, 0]), np.array([3.0, -1]),
                               np.array([0.0, 1]))
    assert (t, k) == pytest.approx((3.0, 1.0))
    assert g.line_intersection(np.zeros(2), np.array([1.0, 0]), np.ones(2), np.array([2.0, 0]))\
        is None
    a = g.obb_corners(0, 0, 0.0, 2, 2)
    assert g.convex_polygons_overlap(a, g.obb_corners(1.5, 0, math.pi / 4, 2, 2))
    assert not g.convex_polygons_overlap(a, g.obb_corners(2.5, 0, 0.0, 0.8, 0.8))


def test_resample_polyline_spacing():
    p = g.resample_polyline(np.array([[0, 0], [3.5, 0]], float), 1.0)
    assert np.allclose(p[:, 0], [0, 1, 2, 3, 3.5])
    assert g.polyline_length(p) == pytest.approx(3.5)
