"""Steering perturbations for recovery data (noise injection while the expert drives).

The expert's frames never show the ego off its lane, so a model trained on them never sees
the way back (docs/interactionnet-probes.md, "Two more joint epochs"). Codevilla et al. 2018
("End-to-end Driving via Conditional Imitation Learning", sec. V-B) inject short,
triangular steering noise into the expert's control while collecting, and record only what
the expert did. Here the labels are the ego's recorded futures, so a frame is kept only if
no perturbed tick lies between it and the end of its horizon: the frames right after a
perturbation show the ego off the lane centre, and their futures are the expert's own
recovery. While a perturbation lasts the expert's steering is held (its feedback is cut
off), so the ego really leaves the lane centre.

A :class:`Perturber` is one route's schedule: deterministic in the route's seed. The gap
before each perturbation is drawn when the previous one ends; a perturbation whose start
falls while the ego is slower than ``min_speed`` waits until it is faster (steering a
standing car shows nothing).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RECOVERY_SEED = 0x7EC0
"""Mixed into the route seed so the schedule's draws are independent of the world's."""


@dataclass(frozen=True)
class PerturbConfig:
    """How often and how hard the expert's steering is perturbed.

    Attributes:
        every_s: mean gap from the end of one perturbation to the start of the next, s; each
            gap is drawn uniformly from [0.5, 1.5] times this.
        first_s: earliest start of the first perturbation, s of game time.
        duration_s: (min, max) length of one perturbation, s, drawn uniformly.
        peak_steer: (min, max) size of the added steer at the triangle's peak, steer units
            (1 = the 35 deg lock), drawn uniformly; the side (left or right) is a fair coin.
        min_speed: no perturbation starts below this ego speed, m/s.
    """

    every_s: float = 10.0
    first_s: float = 4.0
    duration_s: tuple[float, float] = (0.5, 1.25)
    peak_steer: tuple[float, float] = (0.15, 0.35)
    min_speed: float = 3.0

    def __post_init__(self) -> None:
        lo, hi = self.duration_s
        slo, shi = self.peak_steer
        if not (self.every_s > 0 and self.first_s >= 0 and 0 < lo <= hi and 0 <= slo <= shi <= 1
                and self.min_speed >= 0):
            raise ValueError(f"invalid PerturbConfig {self}")


RECOVERY = PerturbConfig()
"""The ``ib-collect --recovery`` preset. On 5 ``training`` routes it put only 2.5 % of the
kept frames more than 0.5 m off the route, and collisions ended 2 of the 5 recordings
(docs/interactionnet-probes.md, "Recovery data"): ``--augment`` gives more such frames."""


class Perturber:
    """One route's steering perturbations.

    Args:
        config: the schedule's settings.
        seed: the route's seed (the schedule depends on nothing else).
    """

    def __init__(self, config: PerturbConfig, seed: int) -> None:
        self.config = config
        self.rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, RECOVERY_SEED])
        self.next_start = config.first_s
        self.start = self.end = self.peak = 0.0
        self.active = False
        self.count = 0
        self.t = self.hold = 0.0

    def update(self, t: float, speed: float) -> bool:
        """Advance to game time ``t`` (s) with the ego at ``speed`` (m/s); True while a
        perturbation is active. Call once per tick, in time order, before :meth:`steer`."""
        c = self.config
        if self.active and t >= self.end:
            self.active = False
            self.next_start = self.end + float(self.rng.uniform(0.5, 1.5)) * c.every_s
        if not self.active and t >= self.next_start and speed >= c.min_speed:
            self.active = True
            self.start = t
            self.end = t + float(self.rng.uniform(*c.duration_s))
            self.peak = float(self.rng.uniform(*c.peak_steer)) * float(self.rng.choice((-1, 1)))
            self.count += 1
        self.t = t
        return self.active

    def steer(self, steer: float) -> float:
        """The steer to execute this tick, given the agent's ``steer``.

        While a perturbation is active the agent's own steering is cut off: the steer is
        held at the agent's value of the perturbation's first tick, plus the triangular
        offset, kept in [-1, 1]. (Added to the expert's live steer instead, the offset was
        corrected within the perturbation itself: on one route the kept frames' 90th
        percentile offset from the route was 0.11 m.)
        """
        if not self.active:
            return float(steer)
        if self.t == self.start:  # the perturbation's first tick
            self.hold = float(steer)
        u = (self.t - self.start) / (self.end - self.start)
        offset = self.peak * (1.0 - abs(2.0 * u - 1.0))
        return float(min(1.0, max(-1.0, self.hold + offset)))
