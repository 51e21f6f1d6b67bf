"""Frames, transforms and projection (public: PointPainting uses these).

Frames
------
* **world**: right-handed, x/y on the ground, z up, yaw rad CCW from +x
  (:mod:`harness.world.layout`).
* **ego** (CARLA axes): origin at the ego box centre on the ground, x forward,
  y *right*, z up. A world point ``w`` is ``p = diag(1, -1, 1) R(-yaw) (w - o)``.
* **sensor** (CARLA axes): a sensor declared at ``x, y, z, roll, pitch, yaw``
  (m, degrees) in the ego frame; ``yaw > 0`` turns the sensor to the right and
  ``pitch > 0`` up, as in CARLA. :func:`carla_rotation` is the CARLA
  ``Transform.get_matrix`` rotation (sensor axes -> ego axes).
* **camera optical** (OpenCV): x right, y down, z along the optical axis,
  ``p_cv = (y, -z, x)`` of the sensor-frame point.

Pixels: ``K = [[f, 0, W/2], [0, f, H/2], [0, 0, 1]]`` with
``f = W / (2 tan(fov / 2))`` (CARLA); a projected point ``(u, v)`` falls in
pixel column ``floor(u)``, row ``floor(v)`` (pixel centres at ``+0.5``).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

CV_FROM_SENSOR = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""(3, 3) rotation taking sensor-frame (CARLA) vectors to the OpenCV optical frame."""


class Mount(Protocol):
    """Anything with a CARLA mounting pose (``SensorSpec`` is one)."""

    x: float
    y: float
    z: float
    roll: float
    pitch: float
    yaw: float


class EgoPose(Protocol):
    """Anything with the ego's planar pose (``EgoState`` is one)."""

    x: float
    y: float
    yaw: float


def carla_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """(3, 3) CARLA rotation for angles in degrees: child axes -> parent axes.

    Columns are the child's x (forward), y (right) and z (up) axes written in
    the parent frame, as in ``carla.Transform.get_matrix``.
    """
    cr, sr = math.cos(math.radians(roll)), math.sin(math.radians(roll))
    cp, sp = math.cos(math.radians(pitch)), math.sin(math.radians(pitch))
    cy, sy = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    return np.array(
        [
            [cp * cy, cy * sp * sr - sy * cr, -cy * sp * cr - sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, -sy * sp * cr + cy * sr],
            [sp, -cp * sr, cp * cr],
        ]
    )


def sensor_to_ego(mount: Mount) -> np.ndarray:
    """(4, 4) homogeneous transform taking sensor-frame points to the ego frame."""
    t = np.eye(4)
    t[:3, :3] = carla_rotation(mount.roll, mount.pitch, mount.yaw)
    t[:3, 3] = (mount.x, mount.y, mount.z)
    return t


def ego_to_world(ego: EgoPose) -> np.ndarray:
    """(4, 4) transform taking ego-frame (CARLA axes) points to the world frame.

    The ego origin is on the ground (world z = 0: the towns are flat).
    """
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    t = np.eye(4)
    # ego x (forward) = (c, s, 0); ego y (right) = (s, -c, 0); ego z = up.
    t[:3, :3] = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, 1.0]])
    t[:3, 3] = (ego.x, ego.y, 0.0)
    return t


def world_to_ego(ego: EgoPose) -> np.ndarray:
    """(4, 4) inverse of :func:`ego_to_world`."""
    return invert(ego_to_world(ego))


def invert(t: np.ndarray) -> np.ndarray:
    """Inverse of a rigid (4, 4) transform."""
    out = np.eye(4)
    out[:3, :3] = t[:3, :3].T
    out[:3, 3] = -t[:3, :3].T @ t[:3, 3]
    return out


def camera_from_ego(cam: Mount) -> np.ndarray:
    """(4, 4) transform taking ego-frame points to the camera optical frame."""
    t = np.eye(4)
    t[:3, :3] = CV_FROM_SENSOR
    return t @ invert(sensor_to_ego(cam))


def camera_from_sensor(cam: Mount, sensor: Mount) -> np.ndarray:
    """(4, 4) transform taking points of ``sensor`` (e.g. a LiDAR) to ``cam``'s optical frame."""
    return camera_from_ego(cam) @ sensor_to_ego(sensor)


def focal_length(width: int, fov_deg: float) -> float:
    """Pinhole focal length in pixels, ``W / (2 tan(fov / 2))`` (CARLA)."""
    return width / (2.0 * math.tan(math.radians(fov_deg) / 2.0))


def intrinsics(width: int, height: int, fov_deg: float) -> np.ndarray:
    """(3, 3) pinhole K of a CARLA camera (square pixels, principal point at the centre)."""
    f = focal_length(width, fov_deg)
    return np.array([[f, 0.0, width / 2.0], [0.0, f, height / 2.0], [0.0, 0.0, 1.0]])


def transform_points(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) points (extra columns are ignored); returns (N, 3)."""
    p = np.asarray(points, dtype=np.float64)[:, :3]
    return p @ t[:3, :3].T + t[:3, 3]


def project(
    points_cv: np.ndarray, k: np.ndarray, width: int, height: int, near: float = 1e-3
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Project (N, 3) optical-frame points with K.

    Returns ``uv`` (N, 2) float64 continuous pixel coordinates, ``depth`` (N,)
    along the optical axis (m) and ``valid`` (N,) bool: in front of the camera
    (depth > near) and inside the image.
    """
    p = np.asarray(points_cv, dtype=np.float64)
    z = p[:, 2]
    safe = np.where(z > near, z, 1.0)
    u = k[0, 0] * p[:, 0] / safe + k[0, 2]
    v = k[1, 1] * p[:, 1] / safe + k[1, 2]
    valid = (z > near) & (u >= 0) & (u < width) & (v >= 0) & (v < height)
    return np.stack([u, v], axis=1), z, valid


def points_to_pixels(
    points: np.ndarray, sensor: Mount, cam: Mount, width: int, height: int, fov: float
) -> tuple[np.ndarray, np.ndarray]:
    """Project (N, >=3) points of ``sensor`` (e.g. LiDAR (N, 4)) into a camera.

    Returns ``pixels`` (N, 2) int64 (column, row), meaningful where ``valid``
    (N,) bool is true (in front of the camera and inside the image).
    """
    p_cv = transform_points(camera_from_sensor(cam, sensor), points)
    uv, _, valid = project(p_cv, intrinsics(width, height, fov), width, height)
    return np.floor(uv).astype(np.int64), valid
