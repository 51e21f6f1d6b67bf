"""Temporal LiDAR, as LAV stacks it: the current sweep and earlier ones about
``sweep_gap_s`` apart, each moved into the ego frame of now (ego motion from the poses) and
tagged with a one-hot time code, so a still single sweep is no longer all the model sees.

[LAV] ``get_stacked_lidar`` / ``ekf.move_lidar_points``: 3 time slices 0.25 s apart, each
point with a one-hot code of its slice (``../shared/spec/agents.md`` A2.2). The paper is
silent on temporal input.

Frames: ego x forward, y right, z up (m); poses are world (x, y, yaw CCW, rad). Only the
planar pose moves a sweep: z is kept, as the ground is flat in the simulator.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.collect.sample import ego_to_world_xy, world_to_ego_xy


def move_sweep(points: np.ndarray, pose_then: np.ndarray, pose_now: np.ndarray) -> np.ndarray:
    """(P, C) points in the ego frame of ``pose_then`` -> the same points (a float32 copy)
    in the ego frame of ``pose_now``; columns after x, y are kept."""
    out = np.array(points, dtype=np.float32)
    if out.shape[0] and not np.array_equal(pose_then, pose_now):
        world = ego_to_world_xy(out[:, :2], np.asarray(pose_then, np.float64))
        out[:, :2] = world_to_ego_xy(world, np.asarray(pose_now, np.float64))
    return out


def stack_sweeps(sweeps: Sequence[np.ndarray | None], raw_dim: int) -> np.ndarray:
    """Concatenate sweeps (``sweeps[0]`` now, then older ones; each (P_k, >= 4) x, y, z,
    intensity in the ego frame of now; None where no sweep is that old, e.g. at the start of
    a route) into (sum P_k, raw_dim) float32: x, y, z, intensity and, with more than one
    slice, a one-hot time code (column 4 + k for slice k).

    Raises:
        ValueError: ``raw_dim`` is not 4 (one slice) or 4 + the number of slices.
    """
    n = len(sweeps)
    want = 4 if n == 1 else 4 + n
    if raw_dim != want:
        raise ValueError(f"{n} LiDAR slice(s) need {want} point columns, not {raw_dim}")
    parts = []
    for k, pts in enumerate(sweeps):
        if pts is None or len(pts) == 0:
            continue
        part = np.zeros((len(pts), raw_dim), np.float32)
        part[:, :4] = pts[:, :4]
        if n > 1:
            part[:, 4 + k] = 1.0
        parts.append(part)
    return np.concatenate(parts) if parts else np.zeros((0, raw_dim), np.float32)


@dataclass
class _Sweep:
    frame: int
    t: float
    pose: np.ndarray  # (3,) world x, y, yaw
    points: np.ndarray  # (P, 4) ego frame of ``pose``


class SweepBuffer:
    """The agent's recent LiDAR sweeps, to stack ``sweeps`` slices ``gap_s`` apart.

    A sweep is kept once per sensor frame (the rig repeats a sweep between rotations). For
    slice k, :meth:`select` takes the kept sweep whose age is nearest to ``k * gap_s``
    (ties: the older one), if it is within ``gap_s / 2`` of it. At a 10 Hz LiDAR the 0.25 s
    slice is the sweep 0.3 s old, the 0.5 s slice the one 0.5 s old; the 4 Hz training
    samples see 0.2-0.3 s gaps too (their sweep is the last one of a 10 Hz LiDAR).
    """

    def __init__(self, sweeps: int, gap_s: float) -> None:
        self.sweeps, self.gap_s = sweeps, gap_s
        self.kept: list[_Sweep] = []

    def is_new(self, frame: int) -> bool:
        """Whether sensor ``frame`` is not the newest kept sweep (so :meth:`add` would keep it)."""
        return not self.kept or self.kept[-1].frame != frame

    def add(self, frame: int, t: float, pose: np.ndarray, points: np.ndarray) -> None:
        """Keep the sweep of sensor ``frame`` (ignored if already kept); drop what is too old."""
        if not self.is_new(frame):
            return
        self.kept.append(_Sweep(frame, t, np.asarray(pose, np.float64), points))
        horizon = (self.sweeps - 0.5) * self.gap_s + 1e-6
        self.kept = [s for s in self.kept if t - s.t <= horizon]

    def select(self, pose_now: np.ndarray) -> list[np.ndarray | None]:
        """Slices 0..sweeps-1 in the ego frame of ``pose_now`` (slice 0: the newest sweep)."""
        if not self.kept:
            return [None] * self.sweeps
        newest = self.kept[-1]
        out: list[np.ndarray | None] = []
        for k in range(self.sweeps):
            want = k * self.gap_s
            best, err = None, self.gap_s / 2 + 1e-6
            for s in self.kept:  # oldest first: a tie keeps the older sweep
                e = abs((newest.t - s.t) - want)
                if e < err - 1e-9:
                    best, err = s, e
            out.append(None if best is None else move_sweep(best.points, best.pose, pose_now))
        return out


__all__ = ["SweepBuffer", "move_sweep", "stack_sweeps"]
