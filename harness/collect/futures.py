"""Future trajectories from the recorded rollout: the paper's J = {p_t}, t = 1..T.

A sample's futures are only known T samples later, so the collector pushes every sample
with a :class:`Snapshot` of the poses at that moment into a :class:`FutureBuffer`; a
sample comes out once the T following snapshots exist (or the route ended, in which case
the missing steps are masked). Positions are in the ego frame of the sample's own pose.

A frame time may hold no sample (a frame not recorded) or several: a shifted twin
(:mod:`harness.collect.augment`) shares its frame's snapshot, and its ego future is the
recorded path with the shift fading out over ``recover_m``.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from harness.collect.sample import FrameSample, world_to_ego_xy


@dataclass(frozen=True)
class Snapshot:
    """Poses at one sample time.

    Attributes:
        ego_pose: (3,) world x, y (m), yaw (rad, CCW).
        ids: (V,) int64 ids of the vehicles present. xy: (V, 2) their world positions, m.
    """

    ego_pose: np.ndarray
    ids: np.ndarray
    xy: np.ndarray


def futures(snapshots: list[Snapshot], agent_ids: np.ndarray, horizon: int,
            pose: np.ndarray | None = None, recover_m: float = 15.0,
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Futures of the sample at ``snapshots[0]`` from the snapshots after it.

    Args:
        snapshots: the sample's snapshot followed by up to ``horizon`` later ones.
        agent_ids: (A,) the vehicles whose future is wanted.
        horizon: T.
        pose: (3,) the sample's own ego pose (world x, y, m; yaw, rad) when it is not
            ``snapshots[0].ego_pose`` (a shifted twin); None: that pose.
        recover_m: for a shifted ``pose``: the ego future is the recorded path plus the
            shift (``pose`` minus the recorded position) times ``max(0, 1 - s / recover_m)``,
            s the recorded path's arc length from its start, m.

    Returns:
        ego_future (T, 2) float32, ego_valid (T,) bool, agent_future (A, T, 2) float32,
        agent_valid (A, T) bool; ego frame of ``pose``, zeros where not valid.
    """
    recorded = snapshots[0].ego_pose
    now = recorded if pose is None else np.asarray(pose, float)
    a = agent_ids.shape[0]
    ego_xy = np.zeros((horizon, 2))
    ego_valid = np.zeros(horizon, dtype=bool)
    agent_xy = np.zeros((a, horizon, 2))
    agent_valid = np.zeros((a, horizon), dtype=bool)
    for step, snap in enumerate(snapshots[1:horizon + 1]):
        ego_xy[step] = snap.ego_pose[:2]
        ego_valid[step] = True
        if a and len(snap.ids):
            order = np.argsort(snap.ids, kind="stable")
            sorted_ids = snap.ids[order]
            pos = np.clip(np.searchsorted(sorted_ids, agent_ids), 0, len(sorted_ids) - 1)
            found = sorted_ids[pos] == agent_ids
            agent_xy[found, step] = snap.xy[order[pos[found]]]
            agent_valid[found, step] = True
    shift = now[:2] - recorded[:2]
    if shift.any():
        n = int(ego_valid.sum())  # valid steps are a prefix
        path = np.concatenate([recorded[None, :2], ego_xy[:n]])
        arc = np.cumsum(np.hypot(*np.diff(path, axis=0).T))  # (n,)
        ego_xy[:n] += shift * np.clip(1.0 - arc / recover_m, 0.0, 1.0)[:, None]
    ego = np.where(ego_valid[:, None], world_to_ego_xy(ego_xy, now), 0.0)
    agents = np.where(agent_valid[..., None], world_to_ego_xy(agent_xy, now), 0.0)
    return (ego.astype(np.float32), ego_valid, agents.astype(np.float32), agent_valid)


class FutureBuffer:
    """Samples waiting for their futures.

    Args:
        horizon: T, future steps per sample.
        recover_m: passed to :func:`futures` for shifted twins, m.
    """

    def __init__(self, horizon: int, recover_m: float = 15.0) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.horizon = horizon
        self.recover_m = recover_m
        self.samples: deque[tuple[tuple[FrameSample, np.ndarray | None], ...]] = deque()
        self.snapshots: deque[Snapshot] = deque()

    def push(self, samples: Sequence[FrameSample], snapshot: Snapshot,
             twins: Sequence[FrameSample] = ()) -> list[FrameSample]:
        """Add one frame time's samples and its snapshot; return the completed samples.

        Args:
            samples: recorded at the snapshot's pose (none for a frame not recorded).
            snapshot: the poses at the frame time.
            twins: samples at their own shifted ``ego_pose`` (:mod:`harness.collect.augment`).
        """
        group = [(s, None) for s in samples] + [(s, s.ego_pose) for s in twins]
        self.samples.append(tuple(group))
        self.snapshots.append(snapshot)
        out: list[FrameSample] = []
        while len(self.snapshots) > self.horizon:
            out += self._complete()
        return out

    def waiting(self) -> list[FrameSample]:
        """The samples still waiting for their futures, oldest first."""
        return [s for group in self.samples for s, _ in group]

    def flush(self) -> list[FrameSample]:
        """The route ended: complete every waiting sample with masked missing steps."""
        out: list[FrameSample] = []
        while self.samples:
            out += self._complete()
        return out

    def _complete(self) -> list[FrameSample]:
        group = self.samples.popleft()
        snaps = list(self.snapshots)
        self.snapshots.popleft()
        out = []
        for sample, pose in group:
            ego, ego_valid, agents, agent_valid = futures(
                snaps, sample.agent_id, self.horizon, pose=pose, recover_m=self.recover_m)
            out.append(dataclasses.replace(sample, ego_future=ego, ego_future_valid=ego_valid,
                                           agent_future=agents, agent_future_valid=agent_valid))
        return out
