"""Geometry of the dense route for the privileged planners (vectorised numpy).

A :class:`RouteGeometry` is the dense route (about 1 m spacing) with its
cumulative arc length ``s`` and signed curvature. A :class:`RouteTracker`
follows the ego's progress ``s`` along it with a windowed search (never a
scan of the whole route after the first tick). A :class:`LateralOffset` shifts
the path sideways over an ``s`` interval with smooth ramps (a local detour
around an obstacle onto the neighbouring lane).

Frame: world, right-handed, yaw CCW; a positive lateral offset is to the
*left* of the direction of travel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RouteGeometry:
    """The dense route with arc length and curvature.

    Attributes:
        points: (M, 2) world positions, m.
        yaw: (M,) direction of travel, rad.
        s: (M,) cumulative arc length, m (``s[0] = 0``).
        curvature: (M,) signed path curvature, 1/m (left turn > 0): the
            largest magnitude within +-2 m (conservative for speed limits).
        commands: (M,) RoadOption values.
    """

    points: np.ndarray
    yaw: np.ndarray
    s: np.ndarray
    curvature: np.ndarray
    commands: np.ndarray

    @classmethod
    def from_dense(cls, route) -> RouteGeometry:
        """Build from a :class:`harness.world.layout.DenseRoute` (or any object
        with ``points`` (M, 2), ``yaw`` (M,) and ``commands`` (M,))."""
        pts = np.asarray(route.points, float)[:, :2]
        yaw = np.unwrap(np.asarray(route.yaw, float))
        seg = np.hypot(*np.diff(pts, axis=0).T)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        if pts.shape[0] >= 3:
            dyaw = np.gradient(yaw, s, edge_order=1) if s[-1] > 0 else np.zeros_like(s)
            # Largest |curvature| within +-2 m, with the sign of the local mean:
            # speed limits must see a curve's onset, not a smoothed ramp.
            pad = np.pad(dyaw, 2, mode="edge")
            win = np.lib.stride_tricks.sliding_window_view(pad, 5)
            curv = np.sign(win.mean(-1)) * np.abs(win).max(-1)
        else:
            curv = np.zeros(pts.shape[0])
        cmds = np.asarray(route.commands, int)
        return cls(points=pts, yaw=yaw, s=s, curvature=curv, commands=cmds)

    @property
    def length(self) -> float:
        """Total arc length, m."""
        return float(self.s[-1])

    def pose_at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World ``(x, y, yaw)`` at arc lengths ``s`` (any shape); ``s`` beyond
        the ends extrapolates along the end headings."""
        s = np.asarray(s, float)
        i = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        seg = np.maximum(self.s[i + 1] - self.s[i], 1e-9)
        u = (s - self.s[i]) / seg
        inside = np.clip(u, 0.0, 1.0)
        p0, p1 = self.points[i], self.points[i + 1]
        x = p0[..., 0] + inside * (p1[..., 0] - p0[..., 0])
        y = p0[..., 1] + inside * (p1[..., 1] - p0[..., 1])
        yaw = self.yaw[i] + inside * (self.yaw[i + 1] - self.yaw[i])
        # linear extrapolation past either end
        extra = np.where(u < 0, u, np.where(u > 1, u - 1, 0.0)) * seg
        x = x + extra * np.cos(yaw)
        y = y + extra * np.sin(yaw)
        return x, y, yaw

    def value_at(self, values: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Interpolate a per-point array (e.g. curvature) at arc lengths ``s``."""
        return np.interp(s, self.s, values)

    def project(self, xy: np.ndarray, lo: int, hi: int) -> tuple[np.ndarray, np.ndarray,
                                                                  np.ndarray]:
        """Project (N, 2) points onto route segments ``lo .. hi-1``.

        Returns ``(s, lateral, dist)``, each (N,): the arc length of the closest
        point, the signed lateral offset (left > 0) and the distance, m.
        """
        xy = np.asarray(xy, float).reshape(-1, 2)
        lo = min(max(int(lo), 0), len(self.s) - 2)
        hi = min(max(int(hi), lo + 1), len(self.s) - 1)
        a = self.points[lo:hi]  # (K, 2)
        d = self.points[lo + 1:hi + 1] - a
        seg2 = np.maximum((d**2).sum(-1), 1e-12)  # (K,)
        rel = xy[:, None, :] - a[None]  # (N, K, 2)
        u = np.clip((rel * d[None]).sum(-1) / seg2, 0.0, 1.0)  # (N, K)
        foot = a[None] + u[..., None] * d[None]
        dist2 = ((xy[:, None, :] - foot) ** 2).sum(-1)
        k = dist2.argmin(axis=1)
        n = np.arange(xy.shape[0])
        seg_len = np.sqrt(seg2[k])
        s = self.s[lo + k] + u[n, k] * seg_len
        cross = d[k, 0] * rel[n, k, 1] - d[k, 1] * rel[n, k, 0]
        lateral = np.sign(cross) * np.sqrt(dist2[n, k])
        return s, lateral, np.sqrt(dist2[n, k])


class RouteTracker:
    """The ego's progress along a route, by a windowed nearest-segment search."""

    def __init__(self, geometry: RouteGeometry, back: int = 5, ahead: int = 40) -> None:
        self.geometry = geometry
        self.back = back
        self.ahead = ahead
        self.index: int | None = None
        self.s = 0.0
        self.lateral = 0.0

    def update(self, xy: np.ndarray) -> float:
        """Locate the ego (``xy`` (2,)) and return its arc length ``s``, m."""
        g = self.geometry
        if self.index is None:
            lo, hi = 0, len(g.s) - 1
        else:
            lo, hi = self.index - self.back, self.index + self.ahead
        p = np.asarray(xy, float)[:2]
        s, lat, _ = g.project(p[None], lo, hi)
        self.s, self.lateral = float(s[0]), float(lat[0])
        if self.s >= g.s[-1] - 1e-6:  # past the end: extend along the last heading
            d = p - g.points[-1]
            self.s = float(g.s[-1] + d[0] * np.cos(g.yaw[-1]) + d[1] * np.sin(g.yaw[-1]))
        self.index = int(np.clip(np.searchsorted(g.s, self.s, side="right") - 1, 0,
                                 len(g.s) - 2))
        return self.s


@dataclass(frozen=True)
class LateralOffset:
    """A sideways shift of the path: 0 before ``s0``, a smooth ramp to
    ``offset`` over ``[s0, s1]``, held to ``s2``, ramped back to 0 by ``s3``.

    Attributes:
        s0, s1, s2, s3: arc lengths on the base route, m, ``s0 <= s1 <= s2 <= s3``.
        offset: lateral shift, m (left > 0).
    """

    s0: float
    s1: float
    s2: float
    s3: float
    offset: float

    def __post_init__(self) -> None:
        if not self.s0 <= self.s1 <= self.s2 <= self.s3:
            raise ValueError(f"LateralOffset needs s0<=s1<=s2<=s3, got {self}")

    def at(self, s: np.ndarray) -> np.ndarray:
        """The offset at arc lengths ``s`` (any shape), m."""
        s = np.asarray(s, float)
        up = _smoothstep((s - self.s0) / max(self.s1 - self.s0, 1e-6))
        down = _smoothstep((self.s3 - s) / max(self.s3 - self.s2, 1e-6))
        return self.offset * np.minimum(up, down)

    def slope(self, s: np.ndarray, ds: float = 0.5) -> np.ndarray:
        """d offset / d s at ``s`` (central difference)."""
        return (self.at(np.asarray(s) + ds) - self.at(np.asarray(s) - ds)) / (2 * ds)


def _smoothstep(u: np.ndarray) -> np.ndarray:
    u = np.clip(u, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def path_poses(geometry: RouteGeometry, s: np.ndarray, offset: LateralOffset | None = None
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses ``(x, y, yaw)`` of the (possibly offset) path at arc lengths ``s``."""
    x, y, yaw = geometry.pose_at(s)
    if offset is None:
        return x, y, yaw
    d = offset.at(s)
    x = x - d * np.sin(yaw)
    y = y + d * np.cos(yaw)
    return x, y, yaw + np.arctan(offset.slope(s))
