"""The sparse GNSS target and the high-level command (LAV's ``RoutePlanner``).

The agent receives the route downsampled by the leaderboard rule (a point every
``PLAN_SAMPLE_M`` m and at every command change). Each tick, the planner pops the route
points already reached (the farthest one within ``reach_m`` of the ego, looking no further
than ``window_m`` along the route) and returns the next point and its command: that point
is the paper's "sparse GNSS target", its command the behaviour branch. The collector
labels the data with the same planner on the true pose, the agent runs it on its GNSS
reading, so training and driving see the same targets.

Numbers: LAV ``team_code_v2/planner.py``, ``curr_threshold`` 20 m and ``next_threshold``
75 m (agents spec A2.6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import fields as fields_of
from typing import Any

import numpy as np

from .config import Behavior


@dataclass(frozen=True)
class NavigatorConfig:
    """Route-target settings.

    Attributes:
        reach_m: a route point within this distance counts as reached (LAV 20 m).
        window_m: look at most this far along the route for reached points (LAV 75 m).
        hold_turns: False (default, what the shipped checkpoints were trained with): the
            command is the target's, so a junction's command (LEFT / RIGHT / STRAIGHT) ends
            when the junction's first point is reached, ``reach_m`` before the junction.
            True [ours]: the command is also the junction's while the ego is on the segment
            that leads into the junction's first point or on the junction's own segment
            (by its projection on the sparse route); the target is unchanged.
        hold_exit_m: with ``hold_turns`` [ours], also keep the junction's command for this
            many metres past the junction's last point (0: not at all), while the ego comes
            out of the turn.
    """

    reach_m: float = 20.0
    window_m: float = 75.0
    hold_turns: bool = False
    hold_exit_m: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.hold_turns, bool):
            raise ValueError("hold_turns must be true or false")
        for name, bound in (("reach_m", "> 0"), ("window_m", "> 0"), ("hold_exit_m", ">= 0")):
            value = getattr(self, name)  # hold_exit_m 0: no hold past the junction
            number = (isinstance(value, (int, float)) and not isinstance(value, bool)
                      and math.isfinite(value))
            if not number or not (value >= 0 if bound == ">= 0" else value > 0):
                raise ValueError(f"{name} must be a number {bound}")


def navigator_fields(fields: Any) -> tuple[tuple[str, Any], ...]:
    """``NavigatorConfig`` fields to replace, from a JSON object (the agent config's
    ``navigator`` key); ``NavigatorConfig`` checks their types and ranges.

    Raises:
        ValueError: not an object, an unknown field, or a value of the wrong type or range.
    """
    if not isinstance(fields, dict):
        raise ValueError("must be an object of NavigatorConfig fields")
    known = [f.name for f in fields_of(NavigatorConfig)]
    for name in fields:
        if name not in known:
            raise ValueError(f"unknown field {name!r} (known: {', '.join(known)})")
    NavigatorConfig(**fields)
    return tuple(fields.items())


JUNCTION_OPTIONS = (1, 2, 3)
"""CARLA ``RoadOption`` LEFT, RIGHT, STRAIGHT: the options of a junction's lane points."""


class RouteNavigator:
    """Tracks progress along a sparse route and gives the next target and command.

    Args:
        points: (K, 2) world route points, m (K >= 1).
        commands: (K,) CARLA ``RoadOption`` values.
        config: thresholds.
    """

    def __init__(self, points: np.ndarray, commands: np.ndarray,
                 config: NavigatorConfig | None = None) -> None:
        self.points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        self.commands = np.asarray(commands, dtype=np.int64).reshape(-1)
        if self.points.shape[0] < 1 or self.points.shape[0] != self.commands.shape[0]:
            raise ValueError("a route needs >= 1 point and one command per point")
        self.config = config or NavigatorConfig()
        self.first = 0  # index of the current route[0]

    def step(self, xy: np.ndarray) -> tuple[np.ndarray, int]:
        """Update with the ego's world position; return (target (2,) world, RoadOption)."""
        n = self.points.shape[0]
        if n - self.first == 1:
            return self.points[self.first].copy(), int(self.commands[self.first])
        pos = np.asarray(xy, dtype=np.float64)[:2]
        to_pop, farthest, travelled = 0, -math.inf, 0.0
        for i in range(1, n - self.first):
            if travelled > self.config.window_m:
                break
            j = self.first + i
            travelled += float(np.linalg.norm(self.points[j] - self.points[j - 1]))
            dist = float(np.linalg.norm(self.points[j] - pos))
            if dist <= self.config.reach_m and dist > farthest:
                farthest, to_pop = dist, i
        self.first = min(self.first + to_pop, n - 2)
        target = self.first + 1
        command = int(self.commands[target])
        if self.config.hold_turns:
            j, along = self._segment(pos)
            if int(self.commands[j]) in JUNCTION_OPTIONS:  # inside the junction
                command = int(self.commands[j])
            elif j + 1 < n and int(self.commands[j + 1]) in JUNCTION_OPTIONS:  # leading into it
                command = int(self.commands[j + 1])
            elif (j > 0 and int(self.commands[j - 1]) in JUNCTION_OPTIONS
                  and along < self.config.hold_exit_m):  # just out of it
                command = int(self.commands[j - 1])
        return self.points[target].copy(), command

    def _segment(self, pos: np.ndarray) -> tuple[int, float]:
        """Index of the first point of the sparse segment nearest to ``pos``, searched from the
        segment before the current first point to the one after the target, and how far along
        that segment ``pos`` projects (m)."""
        lo = max(self.first - 1, 0)
        hi = min(self.first + 2, self.points.shape[0] - 1)  # last segment start + 1
        best, best_d, best_along = lo, math.inf, 0.0
        for j in range(lo, hi):
            a, b = self.points[j], self.points[j + 1]
            ab = b - a
            t = float(np.clip(np.dot(pos - a, ab) / max(float(np.dot(ab, ab)), 1e-9), 0.0, 1.0))
            d = float(np.linalg.norm(a + t * ab - pos))
            if d < best_d - 1e-9:
                best, best_d, best_along = j, d, t * float(np.linalg.norm(ab))
        return best, best_along


def behavior(road_option: int) -> Behavior:
    """The behaviour branch of a ``RoadOption`` value."""
    return Behavior.from_road_option(int(road_option))


def to_ego(target_world: np.ndarray, ego_xy: np.ndarray, ego_yaw: float) -> np.ndarray:
    """A world point in the ego frame (x forward, y right), m; ``ego_yaw`` CCW rad."""
    d = np.asarray(target_world, dtype=np.float64)[:2] - np.asarray(ego_xy, dtype=np.float64)[:2]
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    return np.array([c * d[0] + s * d[1], s * d[0] - c * d[1]])


def compass_to_yaw(compass: float) -> float:
    """World yaw (rad, CCW from +x) of an IMU compass reading (rad, clockwise from north)."""
    return (math.pi / 2.0 - compass + math.pi) % (2 * math.pi) - math.pi
