"""Future trajectories from the recorded rollout: the paper's J = {p_t}, t = 1..T.

A sample's futures are only known T samples later, so the collector pushes every sample
with a :class:`Snapshot` of the poses at that moment into a :class:`FutureBuffer`; a
sample comes out once the T following snapshots exist (or the route ended, in which case
the missing steps are masked). Positions are in the ego frame of the sample's own time.
"""

from __future__ import annotations

import dataclasses
from collections import deque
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


def futures(snapshots: list[Snapshot], agent_ids: np.ndarray, horizon: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Futures of the sample at ``snapshots[0]`` from the snapshots after it.

    Args:
        snapshots: the sample's snapshot followed by up to ``horizon`` later ones.
        agent_ids: (A,) the vehicles whose future is wanted.
        horizon: T.

    Returns:
        ego_future (T, 2) float32, ego_valid (T,) bool, agent_future (A, T, 2) float32,
        agent_valid (A, T) bool; ego frame of ``snapshots[0]``, zeros where not valid.
    """
    now = snapshots[0].ego_pose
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
    ego = np.where(ego_valid[:, None], world_to_ego_xy(ego_xy, now), 0.0)
    agents = np.where(agent_valid[..., None], world_to_ego_xy(agent_xy, now), 0.0)
    return (ego.astype(np.float32), ego_valid, agents.astype(np.float32), agent_valid)


class FutureBuffer:
    """Samples waiting for their futures.

    Args:
        horizon: T, future steps per sample.
    """

    def __init__(self, horizon: int) -> None:
        if horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {horizon}")
        self.horizon = horizon
        self.samples: deque[FrameSample] = deque()
        self.snapshots: deque[Snapshot] = deque()

    def push(self, sample: FrameSample, snapshot: Snapshot) -> list[FrameSample]:
        """Add a sample (its futures empty) and its snapshot; return the completed samples."""
        self.samples.append(sample)
        self.snapshots.append(snapshot)
        out = []
        while len(self.snapshots) > self.horizon:
            out.append(self._complete())
        return out

    def flush(self) -> list[FrameSample]:
        """The route ended: complete every waiting sample with masked missing steps."""
        out = []
        while self.samples:
            out.append(self._complete())
        return out

    def _complete(self) -> FrameSample:
        sample = self.samples.popleft()
        snaps = list(self.snapshots)
        self.snapshots.popleft()
        ego, ego_valid, agents, agent_valid = futures(snaps, sample.agent_id, self.horizon)
        return dataclasses.replace(sample, ego_future=ego, ego_future_valid=ego_valid,
                                   agent_future=agents, agent_future_valid=agent_valid)
