"""Kinematic-bicycle forecasts of actors and oriented-box overlap tests (numpy).

The forecast follows the TransFuser autopilot's idea (agents spec A3.4): each
actor keeps its current steering (hence its path curvature) and its current
longitudinal acceleration for the horizon. For a kinematic bicycle referenced
at the rear axle, ``yaw_rate = v * tan(delta) / L``, so a constant steering
angle means a constant path *curvature* ``kappa = tan(delta) / L`` whatever the
speed profile: the path is a circular arc and the position after arc length
``s`` is exact,

    x(s) = x0 + (sin(yaw0 + kappa s) - sin(yaw0)) / kappa
    y(s) = y0 - (cos(yaw0 + kappa s) - cos(yaw0)) / kappa

(a straight line when kappa = 0). The speed integrates ``v' = a`` and stops at
0 (actors never reverse). Everything is vectorised over actors and time.

Boxes are ``(..., 5)`` arrays ``[x, y, yaw, length, width]`` in the world frame
(yaw CCW rad); the overlap test is the separating-axis test of two rectangles.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MAX_CURVATURE = 0.35
"""Largest path curvature a forecast uses, 1/m (a turning radius of ~2.9 m)."""


@dataclass(frozen=True)
class Forecast:
    """Forecast poses of N actors at T future times.

    Attributes:
        t: (T,) times after now, s (``dt, 2 dt, ..., T dt``).
        x, y: (N, T) box-centre positions, m.
        yaw: (N, T) headings, rad.
        speed: (N, T) speeds, m/s (>= 0).
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray


def curvature_from_yaw_rate(speed: np.ndarray, yaw_rate: np.ndarray,
                            min_speed: float = 0.5) -> np.ndarray:
    """Path curvature ``yaw_rate / speed``, 1/m, clipped to :data:`MAX_CURVATURE`;
    0 where ``speed < min_speed`` (the heading change of a near-stopped actor is
    noise). Shapes broadcast; returns float arrays."""
    speed = np.asarray(speed, float)
    yaw_rate = np.asarray(yaw_rate, float)
    safe = np.where(speed >= min_speed, speed, 1.0)
    kappa = np.where(speed >= min_speed, yaw_rate / safe, 0.0)
    return np.clip(kappa, -MAX_CURVATURE, MAX_CURVATURE)


def curvature_from_steer(steer_angle: np.ndarray, wheelbase: float) -> np.ndarray:
    """Curvature ``tan(delta) / L`` of a kinematic bicycle, 1/m (delta rad, left +)."""
    return np.tan(np.asarray(steer_angle, float)) / float(wheelbase)


def arc_poses(x0: np.ndarray, y0: np.ndarray, yaw0: np.ndarray, kappa: np.ndarray,
              s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Poses after arc length ``s`` on circles of curvature ``kappa``.

    ``x0, y0, yaw0, kappa`` broadcast against ``s`` (e.g. (N, 1) against
    (N, T)). Returns ``(x, y, yaw)`` of the broadcast shape. Uses the series
    limit for ``|kappa * s|`` tiny so straight lines are exact.
    """
    kappa = np.asarray(kappa, float)
    s = np.asarray(s, float)
    dyaw = kappa * s
    yaw = yaw0 + dyaw
    # sin(yaw0 + d) - sin(yaw0) = 2 cos(yaw0 + d/2) sin(d/2); divide by kappa
    # as s * sinc(d/2) (numpy sinc is sin(pi x)/(pi x)).
    chord = s * np.sinc(dyaw / (2.0 * np.pi))
    mid = yaw0 + 0.5 * dyaw
    return x0 + chord * np.cos(mid), y0 + chord * np.sin(mid), yaw


def forecast_bicycle(x: np.ndarray, y: np.ndarray, yaw: np.ndarray, speed: np.ndarray,
                     kappa: np.ndarray, accel: np.ndarray | float = 0.0,
                     dt: float = 0.1, steps: int = 30) -> Forecast:
    """Roll N actors forward for ``steps`` steps of ``dt`` s.

    Args:
        x, y, yaw, speed: (N,) current box-centre poses and speeds.
        kappa: (N,) path curvatures (see :func:`curvature_from_yaw_rate`).
        accel: (N,) or scalar longitudinal acceleration, m/s^2, held constant;
            a decelerating actor stops and stays stopped.
        dt, steps: the time grid.
    """
    x, y, yaw, speed = (np.asarray(a, float).reshape(-1, 1) for a in (x, y, yaw, speed))
    kappa = np.asarray(kappa, float).reshape(-1, 1)
    a = np.broadcast_to(np.asarray(accel, float), (x.shape[0],)).reshape(-1, 1)
    t = dt * np.arange(1, steps + 1)  # (T,)
    v = np.maximum(speed + a * t, 0.0)  # (N, T)
    # Time to stop for decelerating actors; arc length is frozen after it.
    with np.errstate(divide="ignore", invalid="ignore"):
        t_stop = np.where(a < 0.0, -speed / np.where(a < 0.0, a, -1.0), np.inf)
    te = np.minimum(t, t_stop)
    s = speed * te + 0.5 * a * te**2
    px, py, pyaw = arc_poses(x, y, yaw, kappa, s)
    return Forecast(t=t, x=px, y=py, yaw=pyaw, speed=v)


def boxes(x, y, yaw, length, width) -> np.ndarray:
    """Stack broadcast arrays into ``(..., 5)`` boxes ``[x, y, yaw, length, width]``."""
    arrs = np.broadcast_arrays(*(np.asarray(a, float) for a in (x, y, yaw, length, width)))
    return np.stack(arrs, axis=-1)


def box_corners(b: np.ndarray) -> np.ndarray:
    """Corners of ``(..., 5)`` boxes as ``(..., 4, 2)``, counter-clockwise:
    front-left, rear-left, rear-right, front-right."""
    b = np.asarray(b, float)
    c, s = np.cos(b[..., 2]), np.sin(b[..., 2])
    hl, hw = 0.5 * b[..., 3], 0.5 * b[..., 4]
    sx = np.array([1.0, -1.0, -1.0, 1.0])
    sy = np.array([1.0, 1.0, -1.0, -1.0])
    lx = sx * hl[..., None]  # (..., 4)
    ly = sy * hw[..., None]
    wx = b[..., 0, None] + c[..., None] * lx - s[..., None] * ly
    wy = b[..., 1, None] + s[..., None] * lx + c[..., None] * ly
    return np.stack([wx, wy], axis=-1)


def boxes_overlap(a: np.ndarray, b: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether oriented boxes ``a`` and ``b`` (``(..., 5)``, broadcast) overlap.

    Separating-axis test on the 4 edge normals. ``margin`` (m) grows each box
    by that much on every side (a positive margin also flags near-misses).
    Touching boxes (zero gap) count as overlapping. Returns a bool array.
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    dx = b[..., 0] - a[..., 0]
    dy = b[..., 1] - a[..., 1]
    ca, sa = np.cos(a[..., 2]), np.sin(a[..., 2])
    cb, sb = np.cos(b[..., 2]), np.sin(b[..., 2])
    hla, hwa = 0.5 * a[..., 3] + margin, 0.5 * a[..., 4] + margin
    hlb, hwb = 0.5 * b[..., 3] + margin, 0.5 * b[..., 4] + margin
    # cos/sin of the relative heading.
    cr = ca * cb + sa * sb
    sr = sa * cb - ca * sb
    acr, asr = np.abs(cr), np.abs(sr)
    # Axes of a: (ca, sa) and (-sa, ca).
    d_a0 = np.abs(ca * dx + sa * dy)
    d_a1 = np.abs(-sa * dx + ca * dy)
    sep = d_a0 > hla + hlb * acr + hwb * asr
    sep |= d_a1 > hwa + hlb * asr + hwb * acr
    # Axes of b: (cb, sb) and (-sb, cb).
    d_b0 = np.abs(cb * dx + sb * dy)
    d_b1 = np.abs(-sb * dx + cb * dy)
    sep |= d_b0 > hlb + hla * acr + hwa * asr
    sep |= d_b1 > hwb + hla * asr + hwa * acr
    return ~sep
