"""gymnasium env ``ib/Route-v0``: drive one route of a town (a thin shell over World).

``reset(seed=..., options={"route": RouteSpec | path to a suite JSON, "route_id": str})``
builds the episode (a suite file gives its first route unless ``route_id`` names one);
without options the env's own route (constructor argument, else :func:`default_route`).

``step(action)`` takes a ``Box(3)`` array ``[throttle, steer, brake]`` or a
:class:`~harness.world.control.VehicleControl`; NaN, inf or out-of-range values raise
:class:`~harness.world.control.InvalidControlError` (never clamped).

Observation (a minimal state dict until the sensors land):

* ``speed``: (1,) ego speed, m/s;
* ``route``: (N, 2) the next N dense-route points every ``route_spacing`` m, in the ego
  frame (CARLA: x forward, y right), m, clipped to +-``ROUTE_BOUND``;
* ``command``: the RoadOption value at the ego's route point (-1 .. 6);
* ``progress``: (1,) share of the route covered, 0 .. 1.

The route's CARLA criteria (:class:`harness.criteria.RouteCriteria`, the route's scoring
profile) run every tick. ``terminated`` when they end the route (completed, deviated,
blocked); ``truncated`` when time runs out: CARLA's route timeout, or the optional
``EnvConfig.time_limit_s``. The reward is the route progress of the tick, m. ``info``:
``route_completion`` (RC, %), ``route_index``, ``route_length_m``, ``t``, ``events`` (this
tick's criteria events), ``status`` (the RouteStatus once ended, else None) and
``collisions`` (this tick's ego collisions); the full
:class:`~harness.world.state.WorldState` is ``env.unwrapped.state``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from harness.criteria import RouteCriteria
from harness.world.config import DEFAULT, WorldConfig
from harness.world.control import VehicleControl
from harness.world.state import WorldState
from harness.world.world import World
from routes.spec import RouteSpec

ROUTE_BOUND = 500.0
"""Bound of the ego-frame route points in the observation space, m."""


@dataclass(frozen=True)
class EnvConfig:
    """Settings of :class:`RouteEnv`.

    Attributes:
        world: the world config (dt, densities, ...).
        route_points: N, route points in the observation.
        route_spacing: spacing of those points along the dense route, m.
        time_limit_s: an extra episode time limit, s (None: only CARLA's route timeout).
    """

    world: WorldConfig = field(default_factory=lambda: DEFAULT)
    route_points: int = 10
    route_spacing: float = 2.0
    time_limit_s: float | None = None


def default_route(town: str = "town01", length_m: float = 150.0) -> RouteSpec:
    """A short deterministic route: from the town's first spawn point, ``length_m`` m
    along the lane graph (first successor at every junction)."""
    from harness.world.towns import get_town

    m = get_town(town)
    x, y, yaw = (float(v) for v in m.spawn_points[0])
    q = m.lane_at((x, y), yaw)
    li, s, left = q.lane_index, q.s, length_m
    while True:
        lane = m.lane(li)
        if lane.length - s >= left or not m.successors(li):
            end = lane.position(min(lane.length, s + left), 0.0)
            break
        left -= lane.length - s
        li, s = m.successors(li)[0], 0.0
    return RouteSpec("default", town, ((x, y), (float(end[0]), float(end[1]))),
                     traffic_density=0.3, pedestrian_density=0.3, seed=0)


def load_route(source: RouteSpec | str | Path, route_id: str | None = None) -> RouteSpec:
    """A RouteSpec as given, or read from a suite JSON file (first route or ``route_id``)."""
    if isinstance(source, RouteSpec):
        return source
    from routes.load import load_suite_file

    suite = load_suite_file(source)
    if route_id is None:
        return suite.routes[0]
    return suite.subset([route_id]).routes[0]


class RouteEnv(gym.Env):
    """Drive a route (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, route: RouteSpec | str | None = None,
                 config: EnvConfig | None = None) -> None:
        self.config = config or EnvConfig()
        self._route_source = route
        self.world = World(self.config.world)
        n = self.config.route_points
        self.action_space = spaces.Box(low=np.array([0.0, -1.0, 0.0], np.float32),
                                       high=np.array([1.0, 1.0, 1.0], np.float32),
                                       dtype=np.float32)
        self.observation_space = spaces.Dict({
            "speed": spaces.Box(0.0, 100.0, (1,), np.float32),
            "route": spaces.Box(-ROUTE_BOUND, ROUTE_BOUND, (n, 2), np.float32),
            "command": spaces.Discrete(8, start=-1),
            "progress": spaces.Box(0.0, 1.0, (1,), np.float32),
        })
        self.route_spec: RouteSpec | None = None
        self.state: WorldState | None = None
        self.criteria: RouteCriteria | None = None

    def reset(self, *, seed: int | None = None,
              options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Start an episode; returns (observation, info)."""
        super().reset(seed=seed)
        options = options or {}
        source = options.get("route", self._route_source)
        spec = default_route() if source is None else load_route(source, options.get("route_id"))
        self.route_spec = spec
        world_seed = int(seed) if seed is not None else int(self.np_random.integers(2**31 - 1))
        state = self.world.reset(spec, world_seed)
        self.criteria = RouteCriteria(spec.profile, self.world.route, self.world.map, spec)
        self._last_index = self.world.route_index
        return self._obs(state), self._info(state, [], None)

    def step(self, action) -> tuple[dict, float, bool, bool, dict]:
        """Apply ``action`` for one tick; returns (obs, reward, terminated, truncated, info)."""
        if isinstance(action, VehicleControl):
            control = action
        else:
            a = np.asarray(action, dtype=np.float64).reshape(3)
            control = VehicleControl(throttle=float(a[0]), steer=float(a[1]), brake=float(a[2]))
        state = self.world.step(control)
        w = self.world
        events, status = self.criteria.update(state)
        reward = float(w.route_index - self._last_index)
        self._last_index = w.route_index
        limit = self.config.time_limit_s
        truncated = bool((status is not None and self.criteria.timeout.ended
                          and not self.criteria.completion.completed)
                         or (status is None and limit is not None and state.t >= limit))
        terminated = bool(status is not None and not truncated)
        return self._obs(state), reward, terminated, truncated, self._info(state, events, status)

    def _obs(self, state: WorldState) -> dict:
        w, c = self.world, self.config
        e = state.ego
        stride = max(1, int(round(c.route_spacing)))
        idx = w.route_index + stride * np.arange(1, c.route_points + 1)
        pts = w.route.points[np.minimum(idx, len(w.route.points) - 1)]
        d = pts - np.array([e.x, e.y])
        cy, sy = math.cos(e.yaw), math.sin(e.yaw)
        local = np.stack([d[:, 0] * cy + d[:, 1] * sy, d[:, 0] * sy - d[:, 1] * cy], axis=1)
        return {
            "speed": np.array([min(e.speed, 100.0)], np.float32),
            "route": np.clip(local, -ROUTE_BOUND, ROUTE_BOUND).astype(np.float32),
            "command": int(w.route.commands[w.route_index]),
            "progress": np.array([min(max(w.route_completion, 0.0), 1.0)], np.float32),
        }

    def _info(self, state: WorldState, events, status) -> dict:
        w = self.world
        self.state = state
        return {"route_completion": float(self.criteria.route_completion),
                "route_index": w.route_index, "route_length_m": float(w.route.length_m),
                "t": state.t, "events": tuple(events),
                "status": None if status is None else status.value,
                "collisions": state.collisions}
