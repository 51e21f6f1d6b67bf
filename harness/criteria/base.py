"""The shared base of the criteria monitors: one tick's inputs, the route, the monitor ABC.

Every monitor reproduces one CARLA criterion (scenario_runner ``atomic_criteria.py``,
metrics spec §2) and reads its thresholds from
:class:`metrics.profiles.CriteriaThresholds`. Where LB1 and LB2 differ in *logic* rather
than in a threshold, the monitor takes a :class:`CodeVersion`.
"""

from __future__ import annotations

import abc
import enum
import math
from functools import cached_property
from typing import Any

import numpy as np

from harness.world.layout import DenseRoute, LaneQuery
from harness.world.state import WorldState
from metrics.records import Event


class CodeVersion(enum.Enum):
    """Which scenario_runner code a monitor reproduces where the versions differ in logic.

    ``LB1``: the ``leaderboard-1.0`` branch; ``LB2``: ``leaderboard-2.0`` (= 2.1).
    """

    LB1 = "lb1"
    LB2 = "lb2"


class Tick:
    """One tick's inputs; the map queries about the ego are made at most once.

    Attributes:
        state: the world after the tick.
        town_map: the town (the TownMap of ``docs/contracts.md``).
        x, y, z: ego box centre, m.
    """

    def __init__(self, state: WorldState, town_map: Any) -> None:
        self.state = state
        self.town_map = town_map
        self.x = float(state.ego.x)
        self.y = float(state.ego.y)
        self.z = float(state.ego.z)

    @property
    def t(self) -> float:
        """Simulation time, s."""
        return float(self.state.t)

    @property
    def location(self) -> tuple[float, float, float]:
        """Ego (x, y, z), m: the location CARLA puts in its events."""
        return (self.x, self.y, self.z)

    @cached_property
    def lane(self) -> LaneQuery | None:
        """The ego's closest lane (``TownMap.lane_at``), or None far from every lane."""
        return self.town_map.lane_at(np.array([self.x, self.y]))

    @cached_property
    def junction(self) -> int | None:
        """The junction id the ego is in (``TownMap.in_junction``), or None."""
        return self.town_map.in_junction(np.array([self.x, self.y]))


class RouteGeometry:
    """The dense route as plain lists, for cheap per-tick window tests.

    Attributes:
        xs, ys: point coordinates, m (M each).
        fx, fy: unit forward vector of each point (from ``DenseRoute.yaw``).
        accum: arc length from the first point to each point, m (sum of chords, as
            CARLA's ``_accum_meters``).
        length: ``accum[-1]``, m. n: number of points M.
        lanes: the lane index of each point.
    """

    def __init__(self, route: DenseRoute) -> None:
        pts = np.asarray(route.points, dtype=float).reshape(-1, 2)
        yaw = np.asarray(route.yaw, dtype=float).reshape(-1)
        if pts.shape[0] < 2 or yaw.shape[0] != pts.shape[0]:
            raise ValueError(
                f"dense route needs >= 2 points and one yaw per point, got "
                f"{pts.shape[0]} points and {yaw.shape[0]} yaws"
            )
        seg = np.hypot(np.diff(pts[:, 0]), np.diff(pts[:, 1]))
        accum = np.concatenate(([0.0], np.cumsum(seg)))
        if accum[-1] <= 0.0:
            raise ValueError("dense route has zero length")
        self.xs: list[float] = pts[:, 0].tolist()
        self.ys: list[float] = pts[:, 1].tolist()
        self.fx: list[float] = np.cos(yaw).tolist()
        self.fy: list[float] = np.sin(yaw).tolist()
        self.accum: list[float] = accum.tolist()
        self.length = float(accum[-1])
        self.n = int(pts.shape[0])
        self.lanes = tuple(route.lane_indices)

    def passed(self, i: int, x: float, y: float) -> bool:
        """CARLA's dot-product test: ``(ego - point_i) . forward_i > 0``."""
        return (x - self.xs[i]) * self.fx[i] + (y - self.ys[i]) * self.fy[i] > 0.0

    def last_passed(self, start: int, window: int, x: float, y: float) -> int:
        """The last index in ``[start, start + window]`` that is passed, else ``start``."""
        index = start
        for i in range(start, min(start + window + 1, self.n)):
            if self.passed(i, x, y):
                index = i
        return index

    def distance(self, i: int, j: int) -> float:
        """Straight-line distance between points i and j, m."""
        return math.hypot(self.xs[j] - self.xs[i], self.ys[j] - self.ys[i])


class Criterion(abc.ABC):
    """A criterion monitor.

    ``update`` runs every tick; ``finish`` once when the route ends (CARLA's
    ``terminate``). ``ended`` is set by the monitors that end the route.
    """

    ended: bool = False

    @abc.abstractmethod
    def update(self, tick: Tick) -> list[Event]:
        """Advance one tick; return the events that happened in it."""

    def finish(self, tick: Tick) -> list[Event]:
        """Emit what CARLA emits at termination (default: nothing)."""
        return []
