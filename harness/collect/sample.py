"""The record of one collected frame, and the world -> ego conversions that fill it.

Frames: the ego frame as CARLA (and :mod:`harness.sensors.projection`): origin at the ego
box centre on the ground, x forward, y right, z up, m; yaws in the ego frame are rad from
+x towards +y (clockwise seen from above, as :mod:`agents.interactionnet.geometry`). World
yaws are CCW from +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FrameSample:
    """One sample (one frame at the collection rate) of a route.

    Attributes:
        route: the route id within its suite.
        index: sample number within the route (0, 1, ...; one per ``1 / fps`` s).
        t: simulation time, s. sim_frame: world tick count.
        rgb: per camera (H, W, 3) uint8 BGR images, in declaration order.
        semantic: per camera (H, W) uint8 semantic ids (:mod:`harness.sensors.semantic`),
            pixel-aligned with ``rgb``.
        lidar: (N, 4) float32 x, y, z (ego frame, m), intensity in [0, 1].
        gnss: (3,) float64 lat, lon (deg), alt (m). imu: (7,) float64 (see harness.sensors.imu).
        speed: ego forward speed, m/s.
        command: CARLA ``RoadOption`` value of the high-level command.
        target_point: (2,) the GNSS target point in the ego frame, m.
        bev: (3, H, W) bool road / lane line / unavailable, the privileged BEV (forward up).
        box: (M, 5) float32 x, y, yaw, length, width of vehicles and pedestrians, ego frame.
        box_cls: (M,) int8 :class:`~harness.world.state.ActorClass`. box_id: (M,) int64.
        ego_future: (T, 2) float32 ego positions at the next T samples, ego frame of now.
        ego_future_valid: (T,) bool, False past the end of the recorded route.
        agent_id: (A,) int64 nearby vehicles with a future. agent_pose: (A, 3) x, y, yaw now.
        agent_future: (A, T, 2) float32 their positions at the next T samples (ego frame now).
        agent_future_valid: (A, T) bool, False where the vehicle was gone or the route over.
        stop: stop-head label: the expert's binding constraint is a light or a stop sign, or
            a red light's stop line is 0 to 15 m ahead (:data:`~harness.collect.collector.
            HAZARD_STOP_M`).
        hazard_kind: 0 none, 1 traffic light, 2 stop sign (the governing one ahead).
        hazard_state: ``LightState`` value of that light (-1 when none / a stop sign).
        hazard_distance: distance to its stop line, m (inf when none).
        ego_pose: (3,) float64 world x, y (m) and yaw (rad, CCW), for figures and checks.
    """

    route: str
    index: int
    t: float
    sim_frame: int
    rgb: tuple[np.ndarray, ...]
    semantic: tuple[np.ndarray, ...]
    lidar: np.ndarray
    gnss: np.ndarray
    imu: np.ndarray
    speed: float
    command: int
    target_point: np.ndarray
    bev: np.ndarray
    box: np.ndarray
    box_cls: np.ndarray
    box_id: np.ndarray
    ego_future: np.ndarray
    ego_future_valid: np.ndarray
    agent_id: np.ndarray
    agent_pose: np.ndarray
    agent_future: np.ndarray
    agent_future_valid: np.ndarray
    stop: bool
    hazard_kind: int
    hazard_state: int
    hazard_distance: float
    ego_pose: np.ndarray

    @property
    def future_steps(self) -> int:
        """Number of known ego future steps (T for every sample but the route's last)."""
        return int(self.ego_future_valid.sum())


def world_to_ego_xy(xy: np.ndarray, ego_pose: np.ndarray) -> np.ndarray:
    """(..., 2) world points -> ego frame (x forward, y right), m."""
    x0, y0, yaw = (float(v) for v in ego_pose[:3])
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.asarray(xy, dtype=np.float64) - (x0, y0)
    fwd = c * d[..., 0] + s * d[..., 1]
    left = -s * d[..., 0] + c * d[..., 1]
    return np.stack([fwd, -left], axis=-1)


def ego_to_world_xy(xy: np.ndarray, ego_pose: np.ndarray) -> np.ndarray:
    """(..., 2) ego-frame points -> world, m; inverse of :func:`world_to_ego_xy`."""
    x0, y0, yaw = (float(v) for v in ego_pose[:3])
    c, s = math.cos(yaw), math.sin(yaw)
    p = np.asarray(xy, dtype=np.float64)
    fwd, left = p[..., 0], -p[..., 1]
    return np.stack([x0 + c * fwd - s * left, y0 + s * fwd + c * left], axis=-1)


def world_to_ego_yaw(yaw: np.ndarray, ego_yaw: float) -> np.ndarray:
    """World yaws (CCW) -> ego-frame yaws (from +x towards +y), wrapped to [-pi, pi)."""
    d = -(np.asarray(yaw, dtype=np.float64) - ego_yaw)
    return (d + math.pi) % (2 * math.pi) - math.pi


def _smooth_image(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """(H, W, 3) uint8: coarse random colours, bilinearly upsampled (camera-like content)."""
    import cv2

    coarse = rng.integers(0, 256, (max(h // 16, 2), max(w // 16, 2), 3)).astype(np.uint8)
    return cv2.resize(coarse, (w, h), interpolation=cv2.INTER_LINEAR)


def random_frame(seed: int = 0, route: str = "0", index: int = 0, horizon: int = 20,
                 image_hw: tuple[int, int] = (160, 320), n_points: int = 2000,
                 n_boxes: int = 4) -> FrameSample:
    """A random but well-formed :class:`FrameSample` (storage tests and benchmarks).

    The first ``n_boxes - 1`` boxes are vehicles with futures, the last a pedestrian.
    """
    rng = np.random.default_rng(seed)
    h, w = image_hw
    m = max(n_boxes, 1)
    box = np.concatenate([rng.uniform(-5, 40, (m, 2)), rng.uniform(-3, 3, (m, 1)),
                          np.tile([[4.5, 2.0]], (m, 1))], axis=1).astype(np.float32)
    cls = np.zeros(m, np.int8)
    cls[-1] = 1  # ActorClass.PEDESTRIAN
    ids = np.arange(100, 100 + m, dtype=np.int64)
    a = m - 1
    valid = np.ones((a, horizon), bool)
    if a:
        valid[0, horizon // 2:] = False
    steps = np.arange(1, horizon + 1, dtype=np.float32)[:, None]
    return FrameSample(
        route=route, index=index, t=index * 0.25, sim_frame=index * 5,
        rgb=tuple(_smooth_image(rng, h, w) for _ in range(3)),
        semantic=tuple(rng.integers(0, 23, (h, w), dtype=np.uint8) for _ in range(3)),
        lidar=np.concatenate([rng.uniform(-9, 60, (n_points, 2)), rng.uniform(0, 3, (n_points, 1)),
                              rng.uniform(0, 1, (n_points, 1))], axis=1).astype(np.float32),
        gnss=np.array([42.0 + 1e-5 * seed, 2.0, 0.0]), imu=rng.normal(size=7),
        speed=float(rng.uniform(0, 10)), command=int(rng.integers(1, 7)),
        target_point=rng.uniform(-20, 50, 2), bev=rng.random((3, 320, 320)) > 0.5,
        box=box, box_cls=cls, box_id=ids,
        ego_future=(steps * np.array([[2.0, 0.1]])).astype(np.float32),
        ego_future_valid=np.ones(horizon, bool), agent_id=ids[:a], agent_pose=box[:a, :3].copy(),
        agent_future=(box[:a, None, :2] + steps[None] * 1.5).astype(np.float32) * valid[..., None],
        agent_future_valid=valid, stop=bool(rng.integers(0, 2)), hazard_kind=1, hazard_state=0,
        hazard_distance=12.5, ego_pose=np.array([10.0, 20.0, 0.3]),
    )
