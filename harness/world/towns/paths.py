"""Centre-line paths made of straight and circular pieces.

A path is a list of :class:`Piece`. Pieces convert to highway-env lanes
(``StraightLane`` / ``CircularLane``) and can be offset sideways to give the
lanes of a multi-lane road. Convention: ``offset`` > 0 is to the RIGHT of the
direction of travel (lanes of right-hand traffic sit right of the centre line).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, LineType, StraightLane

from harness.world.geometry import line_intersection, wrap_angle


@dataclass(frozen=True)
class Piece:
    """One straight (``radius`` == 0) or circular piece of a path.

    Attributes:
        start: (x, y) start point, m.
        yaw0: heading at the start, rad.
        length: arc length, m.
        radius: 0 for straight; else the circle radius, m.
        turn: +1 for a left (CCW) arc, -1 for a right (CW) arc, 0 if straight.
    """

    start: tuple[float, float]
    yaw0: float
    length: float
    radius: float = 0.0
    turn: int = 0

    @property
    def center(self) -> np.ndarray:
        """Circle centre (arcs only): ``radius`` to the turning side of the start."""
        n = (-math.sin(self.yaw0), math.cos(self.yaw0))
        return np.array([self.start[0] + self.turn * self.radius * n[0],
                         self.start[1] + self.turn * self.radius * n[1]])

    def point(self, s: float) -> np.ndarray:
        """World point at arc length ``s`` on the piece."""
        if self.turn == 0:
            return np.array([self.start[0] + s * math.cos(self.yaw0),
                             self.start[1] + s * math.sin(self.yaw0)])
        c = self.center
        phi0 = self.yaw0 - self.turn * math.pi / 2
        phi = phi0 + self.turn * s / self.radius
        return c + self.radius * np.array([math.cos(phi), math.sin(phi)])

    def yaw(self, s: float) -> float:
        """Heading at arc length ``s``."""
        return self.yaw0 if self.turn == 0 else self.yaw0 + self.turn * s / self.radius

    @property
    def end(self) -> np.ndarray:
        return self.point(self.length)

    @property
    def yaw1(self) -> float:
        return self.yaw(self.length)

    def offset(self, off: float) -> Piece:
        """The parallel piece ``off`` m to the right (negative: left)."""
        rn = (math.sin(self.yaw0), -math.cos(self.yaw0))
        start = (self.start[0] + off * rn[0], self.start[1] + off * rn[1])
        if self.turn == 0:
            return Piece(start, self.yaw0, self.length)
        r = self.radius + self.turn * off
        if r <= 0.1:
            raise ValueError(f"offset {off} m collapses an arc of radius {self.radius} m")
        return Piece(start, self.yaw0, self.length * r / self.radius, r, self.turn)

    def trimmed(self, s0: float, s1: float) -> Piece:
        """The sub-piece between arc lengths s0 < s1 (rescaled for arcs)."""
        p = self.point(s0)
        return Piece((float(p[0]), float(p[1])), self.yaw(s0), s1 - s0, self.radius, self.turn)

    def to_lane(self, width: float, line_types, speed_limit: float) -> AbstractLane:
        """The highway-env lane of this piece."""
        lt = list(line_types) if line_types is not None else [LineType.NONE, LineType.NONE]
        if self.turn == 0:
            e = self.end
            return StraightLane(np.array(self.start, float), e, width=width, line_types=lt,
                                speed_limit=speed_limit)
        phi0 = self.yaw0 - self.turn * math.pi / 2
        phi1 = phi0 + self.turn * self.length / self.radius
        # highway-env's clockwise=True means the phase increases (CCW in our frame).
        return CircularLane(self.center, self.radius, phi0, phi1, clockwise=self.turn > 0,
                            width=width, line_types=lt, speed_limit=speed_limit)

    def sample(self, step: float = 1.0) -> np.ndarray:
        """(K, 2) points along the piece, both ends included."""
        n = max(1, int(math.ceil(self.length / step)))
        return np.array([self.point(self.length * i / n) for i in range(n + 1)])


Path = list[Piece]


def path_length(path: Path) -> float:
    """Total arc length of a path, m."""
    return float(sum(p.length for p in path))


def fillet(points, radius: float | None = None, min_straight: float = 0.0) -> Path:
    """A path through polyline ``points`` with each corner rounded by an arc.

    Args:
        points: (N, 2) control points; the path starts at the first and ends at
            the last, tangent to the first and last segments.
        radius: arc radius, m; None gives the largest arc that fits.
        min_straight: straight length kept at both ends of the path, m.
    """
    p = np.asarray(points, dtype=float)
    n = len(p)
    seg = np.diff(p, axis=0)
    lens = np.linalg.norm(seg, axis=1)
    yaws = np.arctan2(seg[:, 1], seg[:, 0])
    # tangent length available on each side of each corner
    t = np.zeros(n)
    for i in range(1, n - 1):
        th = abs(wrap_angle(yaws[i] - yaws[i - 1]))
        if th < 1e-6:
            continue
        avail_in = lens[i - 1] - min_straight if i == 1 else lens[i - 1] / 2
        avail_out = lens[i] - min_straight if i == n - 2 else lens[i] / 2
        tmax = min(avail_in, avail_out)
        if tmax <= 0:
            raise ValueError(f"no room for a corner at control point {i}: {p[i].tolist()}")
        t[i] = tmax if radius is None else min(radius * math.tan(th / 2), tmax)
    path: Path = []
    cur = p[0].copy()
    for i in range(n - 1):
        a = p[i] + (seg[i] / lens[i]) * t[i]
        b = p[i + 1] - (seg[i] / lens[i]) * t[i + 1]
        sl = float(np.linalg.norm(b - a))
        if sl > 1e-6:
            path.append(Piece((float(a[0]), float(a[1])), float(yaws[i]), sl))
        cur = b
        if i + 1 < n - 1 and t[i + 1] > 0:
            th = wrap_angle(yaws[i + 1] - yaws[i])
            r = t[i + 1] / math.tan(abs(th) / 2)
            path.append(Piece((float(cur[0]), float(cur[1])), float(yaws[i]), r * abs(th), r,
                              1 if th > 0 else -1))
    return path


def connector_path(p_a, yaw_a: float, p_b, yaw_b: float) -> Path:
    """A smooth path from pose (p_a, yaw_a) to pose (p_b, yaw_b): a straight
    line when collinear, else straight-arc-straight through the crossing of the
    two heading lines, else an S-bend."""
    p_a, p_b = np.asarray(p_a, float), np.asarray(p_b, float)
    ua = np.array([math.cos(yaw_a), math.sin(yaw_a)])
    ub = np.array([math.cos(yaw_b), math.sin(yaw_b)])
    d = p_b - p_a
    dist = float(np.linalg.norm(d))
    if abs(wrap_angle(yaw_b - yaw_a)) < 1e-6 and abs(ua[0] * d[1] - ua[1] * d[0]) < 1e-6:
        return [Piece((float(p_a[0]), float(p_a[1])), yaw_a, dist)]
    hit = line_intersection(p_a, ua, p_b, ub)
    if hit is not None and hit[0] > 1e-3 and hit[1] < -1e-3:
        corner = p_a + hit[0] * ua
        return fillet([p_a, corner, p_b])
    k = dist / 3.0
    return fillet([p_a, p_a + k * ua, p_b - k * ub, p_b])


def trim_path(path: Path, d0: float, d1: float) -> Path:
    """The path without its first ``d0`` and last ``d1`` metres."""
    total = path_length(path)
    lo, hi = d0, total - d1
    if hi - lo < 1.0:
        raise ValueError(f"path of {total:.1f} m too short to trim {d0:.1f} + {d1:.1f} m")
    out: Path = []
    s = 0.0
    for pc in path:
        a, b = max(lo - s, 0.0), min(hi - s, pc.length)
        if b - a > 1e-6:
            out.append(pc.trimmed(a, b) if (a > 0 or b < pc.length) else pc)
        s += pc.length
    return out


def reverse_path(path: Path) -> Path:
    """The same curve travelled the other way."""
    out: Path = []
    for pc in reversed(path):
        e = pc.end
        out.append(Piece((float(e[0]), float(e[1])), wrap_angle(pc.yaw1 + math.pi), pc.length,
                         pc.radius, -pc.turn))
    return out


def offset_path(path: Path, off: float) -> Path:
    """Every piece offset ``off`` m to the right."""
    return [pc.offset(off) for pc in path]


def sample_path(path: Path, step: float = 1.0) -> np.ndarray:
    """(K, 2) points along the whole path (joints not duplicated)."""
    pts = [path[0].sample(step)]
    for pc in path[1:]:
        pts.append(pc.sample(step)[1:])
    return np.concatenate(pts, axis=0)
