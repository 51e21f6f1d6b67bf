"""Shifted twins of recorded frames: recovery data without leaving the expert's path.

The expert's frames never show the ego off its lane (``scripts/recovery_offsets.py``: 0 % of
them more than 0.5 m off the route), so a model trained on them never sees the way back.
ChauffeurNet (Bansal et al. 2018, sec. 5.1, "Synthesizing Perturbations") perturbs the
start of a recorded trajectory and smooths the trajectory back onto the recorded one. Here,
with probability ``probability`` a frame gets a *twin*: the same world with the ego moved
sideways by ``lateral_m`` and turned by ``yaw_deg``, every recorded sensor rendered again
from there, and as its future the expert's recorded path with the shift fading linearly to
zero over ``recover_m`` of arc length (:func:`harness.collect.futures.futures`), in the
twin's own frame. The world itself is never changed: the twin is rendered from a copy of
the state, and the expert drives on from the true pose.

A twin is stored beside its frame with index ``TWIN_INDEX_OFFSET + index``. Frames slower
than ``min_speed`` get none (a standing car does not steer back), nor does a shift that
puts the ego's centre within ``clearance_m`` of another actor's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from harness.world.state import EgoState, WorldState

TWIN_INDEX_OFFSET = 100_000
"""A twin's frame index is this plus its frame's index."""
AUGMENT_SEED = 0x5A17
"""Mixed into the route seed so the twins' draws are independent of the world's."""


@dataclass(frozen=True)
class AugmentConfig:
    """How often and how far frames are shifted.

    Attributes:
        probability: the chance that a frame (at ``min_speed`` or faster) gets a twin.
        lateral_m: (min, max) size of the sideways shift, m, drawn uniformly; the side is
            a fair coin.
        yaw_deg: (min, max) size of the turn, degrees, drawn uniformly; its sign is an
            independent coin.
        recover_m: the twin's future rejoins the recorded path over this arc length, m.
        min_speed: frames slower than this get no twin, m/s.
        clearance_m: no twin whose ego centre is closer than this to another actor's, m.
    """

    probability: float = 0.5
    lateral_m: tuple[float, float] = (0.5, 2.0)
    yaw_deg: tuple[float, float] = (0.0, 10.0)
    recover_m: float = 15.0
    min_speed: float = 2.0
    clearance_m: float = 4.0

    def __post_init__(self) -> None:
        lo, hi = self.lateral_m
        ylo, yhi = self.yaw_deg
        if not (0 <= self.probability <= 1 and 0 <= lo <= hi and 0 <= ylo <= yhi < 90
                and self.recover_m > 0 and self.min_speed >= 0 and self.clearance_m >= 0):
            raise ValueError(f"invalid AugmentConfig {self}")


AUGMENT = AugmentConfig()
"""The ``ib-collect --augment`` preset."""


def shifted_ego(ego: EgoState, lateral_m: float, yaw_rad: float) -> EgoState:
    """``ego`` moved ``lateral_m`` to its left (negative: right) and turned by ``yaw_rad``
    (CCW); everything else (speed, rates, box, lane) is kept."""
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    return replace(ego, x=ego.x - s * lateral_m, y=ego.y + c * lateral_m,
                   yaw=ego.yaw + yaw_rad)


class Augmenter:
    """One route's twins.

    Args:
        config: the shifts' settings.
        seed: the route's seed (the draws depend on nothing else).
    """

    def __init__(self, config: AugmentConfig, seed: int) -> None:
        self.config = config
        self.rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, AUGMENT_SEED])
        self.count = 0

    def twin(self, state: WorldState) -> WorldState | None:
        """A copy of ``state`` with the ego shifted, or None (no twin for this frame).

        The same number of draws is made for every frame, so whether one frame gets a twin
        does not change the next frame's draws.
        """
        c = self.config
        u, side, lat, yside, yaw = self.rng.random(5)
        if u >= c.probability or state.ego.speed < c.min_speed:
            return None
        lateral = (c.lateral_m[0] + lat * (c.lateral_m[1] - c.lateral_m[0])) * (
            1.0 if side < 0.5 else -1.0)
        turn = math.radians(c.yaw_deg[0] + yaw * (c.yaw_deg[1] - c.yaw_deg[0])) * (
            1.0 if yside < 0.5 else -1.0)
        ego = shifted_ego(state.ego, lateral, turn)
        a = state.actors
        if len(a) and float(np.min(np.hypot(a.x - ego.x, a.y - ego.y))) < c.clearance_m:
            return None
        self.count += 1
        return replace(state, ego=ego)
