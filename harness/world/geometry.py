"""Small shared 2-D geometry on the world ground plane (m, rad, CCW yaw).

Pure functions on numpy arrays; no highway-env objects. Polygons are (K, 2)
arrays of vertices in order (either orientation unless stated).
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(a):
    """Wrap an angle (rad, float or array) into [-pi, pi)."""
    if isinstance(a, np.ndarray):
        return (a + np.pi) % (2.0 * np.pi) - np.pi
    return (float(a) + math.pi) % (2.0 * math.pi) - math.pi


def unit(yaw: float) -> np.ndarray:
    """(2,) unit vector of heading ``yaw``."""
    return np.array([math.cos(yaw), math.sin(yaw)])


def left_normal(v: np.ndarray) -> np.ndarray:
    """``v`` rotated by +90 degrees (to its left in the right-handed frame)."""
    return np.array([-v[1], v[0]], dtype=float)


def obb_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """(4, 2) corners of an oriented box centred at (x, y), CCW order starting
    at front-right: front-right, front-left, rear-left, rear-right."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * length, 0.5 * width
    local = np.array([[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]])
    rot = np.array([[c, -s], [s, c]])
    return local @ rot.T + np.array([x, y])


def polygon_bbox(poly: np.ndarray) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) of a polygon or point set."""
    p = np.asarray(poly, dtype=float)
    return float(p[:, 0].min()), float(p[:, 1].min()), float(p[:, 0].max()), float(p[:, 1].max())


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (shoelace), m^2: positive for CCW vertex order."""
    p = np.asarray(poly, dtype=float)
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def point_in_polygon(xy, poly) -> bool:
    """Even-odd ray-casting test; points on the boundary may go either way.

    ``poly`` is a (K, 2) array or, faster in hot loops, a list of (x, y) pairs.
    """
    px, py = float(xy[0]), float(xy[1])
    pts = poly.tolist() if isinstance(poly, np.ndarray) else poly
    inside = False
    xj, yj = pts[-1]
    for xi, yi in pts:
        if (yi > py) != (yj > py) and px < xi + (py - yi) * (xj - xi) / (yj - yi):
            inside = not inside
        xj, yj = xi, yi
    return inside


def points_in_polygon(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Vectorised even-odd test of (N, 2) points against one polygon -> (N,) bool."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    px, py = pts[:, 0:1], pts[:, 1:2]
    xi, yi = poly[:, 0][None, :], poly[:, 1][None, :]
    xj, yj = np.roll(poly[:, 0], 1)[None, :], np.roll(poly[:, 1], 1)[None, :]
    crosses = (yi > py) != (yj > py)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = xi + (py - yi) * (xj - xi) / (yj - yi)
    hits = crosses & (px < x_cross)
    return (hits.sum(axis=1) % 2) == 1


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    return float((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]))


def _on_segment(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """Whether c (known collinear with a-b) lies within the segment's box."""
    eps = 1e-9
    return (min(a[0], b[0]) - eps <= c[0] <= max(a[0], b[0]) + eps) and (
        min(a[1], b[1]) - eps <= c[1] <= max(a[1], b[1]) + eps
    )


def segments_intersect(p1, p2, q1, q2) -> bool:
    """Whether closed segments p1-p2 and q1-q2 intersect (touching counts)."""
    p1, p2, q1, q2 = (np.asarray(v, dtype=float) for v in (p1, p2, q1, q2))
    d1, d2 = _orient(q1, q2, p1), _orient(q1, q2, p2)
    d3, d4 = _orient(p1, p2, q1), _orient(p1, p2, q2)
    if d1 * d2 < 0 and d3 * d4 < 0:
        return True
    eps = 1e-9
    return (
        (abs(d1) < eps and _on_segment(q1, q2, p1))
        or (abs(d2) < eps and _on_segment(q1, q2, p2))
        or (abs(d3) < eps and _on_segment(p1, p2, q1))
        or (abs(d4) < eps and _on_segment(p1, p2, q2))
    )


def line_intersection(p: np.ndarray, u: np.ndarray, q: np.ndarray, v: np.ndarray):
    """Intersection of lines p + t u and q + k v -> (t, k), or None if parallel."""
    den = u[0] * v[1] - u[1] * v[0]
    if abs(den) < 1e-9:
        return None
    w = np.asarray(q, dtype=float) - np.asarray(p, dtype=float)
    t = (w[0] * v[1] - w[1] * v[0]) / den
    k = (w[0] * u[1] - w[1] * u[0]) / den
    return float(t), float(k)


def polylines_intersect(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether two polylines (N, 2) and (M, 2) cross or touch anywhere."""
    ax0, ay0, ax1, ay1 = polygon_bbox(a)
    bx0, by0, bx1, by1 = polygon_bbox(b)
    if ax1 < bx0 or bx1 < ax0 or ay1 < by0 or by1 < ay0:
        return False
    for i in range(len(a) - 1):
        for j in range(len(b) - 1):
            if segments_intersect(a[i], a[i + 1], b[j], b[j + 1]):
                return True
    return False


def convex_polygons_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    """Separating-axis test for two convex polygons (e.g. oriented boxes)."""
    for poly in (a, b):
        n = len(poly)
        for i in range(n):
            edge = poly[(i + 1) % n] - poly[i]
            axis = np.array([-edge[1], edge[0]])
            pa, pb = a @ axis, b @ axis
            if pa.max() < pb.min() or pb.max() < pa.min():
                return False
    return True


def polyline_length(points: np.ndarray) -> float:
    """Total length of a (N, 2) polyline, m."""
    p = np.asarray(points, dtype=float)
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum()) if len(p) > 1 else 0.0


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points at arc lengths 0, spacing, 2 spacing, ... plus the end point."""
    p = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]
    s = np.arange(0.0, total, spacing)
    if total - s[-1] > 1e-6:
        s = np.append(s, total)
    return np.stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])], axis=1)


def band_polygon(left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """Polygon between two polylines sampled at the same stations: ``left``
    forwards then ``right`` backwards."""
    return np.concatenate([np.asarray(left, float), np.asarray(right, float)[::-1]], axis=0)
