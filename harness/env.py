"""gymnasium env ``ib/Route-v0``: drive one route of a town (a thin shell over World).

``reset(seed=..., options={"route": RouteSpec | path to a suite JSON, "route_id": str})``
builds the episode (a suite file gives its first route unless ``route_id`` names one);
without options the env's own route (constructor argument, else :func:`default_route`).

``step(action)`` takes a ``Box(3)`` array ``[throttle, steer, brake]`` or a
:class:`~harness.world.control.VehicleControl`; NaN, inf or out-of-range values raise
:class:`~harness.world.control.InvalidControlError` (never clamped).

Observation without sensors (``sensors=None``, the default), a minimal state dict:

* ``speed``: (1,) ego speed, m/s;
* ``route``: (N, 2) the next N dense-route points every ``route_spacing`` m, in the ego
  frame (CARLA: x forward, y right), m, clipped to +-``ROUTE_BOUND``;
* ``command``: the RoadOption value at the ego's route point (-1 .. 6);
* ``progress``: (1,) share of the route covered, 0 .. 1.

With ``sensors=[...]`` (CARLA-style sensor dicts, :mod:`harness.sensors.specs`; validated
at construction, a bad one raises :class:`~harness.sensors.specs.SensorSpecError`), the
observation is a Dict keyed by sensor id, plus the state dict above under ``"state"``
(so ``"state"`` may not be a sensor id). A :class:`~harness.sensors.rig.SensorRig` is
built at every reset from the route's town, weather and daytime and the reset seed, and
renders after the reset and after every step; entries (copies of the rig's data):

* ``sensor.camera.rgb``: (H, W, 3) uint8, **BGR** like the rig;
* ``sensor.camera.semantic_segmentation``: (H, W) uint8 class ids 0 .. N_CLASSES-1;
* ``sensor.camera.depth``: (H, W) float32 m, 0 .. 1000 (sky: 1000);
* ``sensor.lidar.ray_cast``: a Dict ``{"points": (P, 4) float32, "count": int}``, the
  sweep's ``count`` points (x, y, z m in the sensor frame, intensity 0 .. 1) first, zero
  rows after; ``P = channels * columns``, one return per ray at most (a padded Box passes
  ``check_env`` and batches in vector envs, where a ``Sequence`` space would not);
* ``sensor.other.gnss``: (3,) float64 lat, lon deg, alt m;
* ``sensor.other.imu``: (7,) float64 acc m/s^2, gyro rad/s, compass rad 0 .. 2 pi;
* ``sensor.speedometer``: (1,) float64 forward speed, m/s, 0 .. ``SPEED_BOUND_M_S``.

Space bounds are finite (constants below); a noisy reading falls outside only past
``NOISE_SIGMAS`` standard deviations of the declared (and weather) noise.

A sensor slower than the tick repeats its last data, as CARLA does: ``info["sensor_frames"]``
gives the WorldState frame of each entry, and ``env.unwrapped.input_data`` the rig's raw
``{id: (frame, data)}`` (CARLA's ``input_data``).

The route's CARLA criteria (:class:`harness.criteria.RouteCriteria`, the route's scoring
profile) run every tick. ``terminated`` when they end the route (completed, deviated,
blocked); ``truncated`` when time runs out: CARLA's route timeout, or the optional
``EnvConfig.time_limit_s``. The reward is the route progress of the tick, m. ``info``:
``route_completion`` (RC, %), ``route_index``, ``route_length_m``, ``t``, ``events`` (this
tick's criteria events), ``status`` (the RouteStatus once ended, else None) and
``collisions`` (this tick's ego collisions), with sensors also ``sensor_frames``; the full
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
from harness.sensors.camera import SKY_DEPTH_M
from harness.sensors.rig import SensorRig
from harness.sensors.semantic import N_CLASSES
from harness.sensors.specs import (
    GnssParams,
    ImuParams,
    SensorSpec,
    SensorSpecError,
    SensorType,
    parse_sensor_specs,
)
from harness.sensors.weather import LIDAR_BASE_NOISE_M, LIDAR_NOISE_PER_PRECIP_M
from harness.world.config import DEFAULT, WorldConfig
from harness.world.control import VehicleControl
from harness.world.state import WorldState
from harness.world.world import World
from routes.spec import RouteSpec

ROUTE_BOUND = 500.0
"""Bound of the ego-frame route points in the observation space, m."""
STATE_KEY = "state"
"""Key of the minimal state dict in a sensor observation (reserved: no sensor id)."""

# Finite bounds of the sensor spaces (check_env warns on infinite ones), for the default
# EgoParams (harness/world/ego.py: top speed about 50 m/s, 35 deg lock, 2.9 m wheelbase).
SPEED_BOUND_M_S = 100.0
"""Speedometer bound, m/s (twice the ego's top speed; the state ``speed`` bound too)."""
IMU_ACCEL_BOUND_M_S2 = 1000.0
"""IMU accelerometer bound before noise, m/s^2: the kinematic bicycle's lateral
acceleration ``2 v^2 sin(beta) / L`` is at most about 570 at 50 m/s and full lock."""
IMU_GYRO_BOUND_RAD_S = 20.0
"""IMU gyroscope bound before noise, rad/s: yaw rate ``2 v sin(beta) / L`` <= 11.4."""
MOUNT_ALT_BOUND_M = 10.0
"""GNSS altitude bound before noise, m (flat towns at 0 m, sensors within 3 m of the car)."""
WEATHER_LIDAR_NOISE_MAX_M = LIDAR_BASE_NOISE_M + LIDAR_NOISE_PER_PRECIP_M * 100.0
"""Largest weather LiDAR range noise std, m (precipitation 100, harness/sensors/weather.py)."""
NOISE_SIGMAS = 10.0
"""Room left in a bound for declared Gaussian noise, in standard deviations (plus the bias)."""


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


def lidar_max_points(spec: SensorSpec) -> int:
    """Rows of a LiDAR's padded observation: one return per ray, ``channels * columns``."""
    assert spec.lidar is not None
    return spec.lidar.channels * spec.lidar.columns


def _margin(stds: tuple[float, ...], biases: tuple[float, ...] = ()) -> np.ndarray:
    """Per-axis room for declared sensor noise: ``NOISE_SIGMAS`` std plus the bias."""
    return NOISE_SIGMAS * np.asarray(stds) + np.abs(np.asarray(biases or (0.0,) * len(stds)))


def sensor_space(spec: SensorSpec) -> spaces.Space:
    """The observation space of one declared sensor (see the module docstring)."""
    if spec.type.is_camera:
        assert spec.camera is not None
        h, w = spec.camera.height, spec.camera.width
        if spec.type is SensorType.RGB:
            return spaces.Box(0, 255, (h, w, 3), np.uint8)
        if spec.type is SensorType.SEMANTIC:
            return spaces.Box(0, N_CLASSES - 1, (h, w), np.uint8)
        return spaces.Box(0.0, SKY_DEPTH_M, (h, w), np.float32)
    if spec.type is SensorType.LIDAR:
        p, n = spec.lidar, lidar_max_points(spec)
        assert p is not None
        r = p.range + float(_margin((p.noise_stddev + WEATHER_LIDAR_NOISE_MAX_M,))[0])
        low = np.tile(np.array([-r, -r, -r, 0.0], np.float32), (n, 1))
        high = np.tile(np.array([r, r, r, 1.0], np.float32), (n, 1))
        return spaces.Dict({"points": spaces.Box(low, high, dtype=np.float32),
                            "count": spaces.Discrete(n + 1)})
    if spec.type is SensorType.GNSS:
        g = spec.gnss or GnssParams()
        alt = MOUNT_ALT_BOUND_M + _margin((g.noise_alt_stddev,), (g.noise_alt_bias,))[0]
        return spaces.Box(np.array([-90.0, -180.0, -alt]), np.array([90.0, 180.0, alt]),
                          dtype=np.float64)
    if spec.type is SensorType.IMU:
        m = spec.imu or ImuParams()
        acc = IMU_ACCEL_BOUND_M_S2 + _margin(
            (m.noise_accel_stddev_x, m.noise_accel_stddev_y, m.noise_accel_stddev_z))
        gyro = IMU_GYRO_BOUND_RAD_S + _margin(
            (m.noise_gyro_stddev_x, m.noise_gyro_stddev_y, m.noise_gyro_stddev_z),
            (m.noise_gyro_bias_x, m.noise_gyro_bias_y, m.noise_gyro_bias_z))
        high = np.concatenate([acc, gyro, [2 * math.pi]])
        return spaces.Box(np.concatenate([-acc, -gyro, [0.0]]), high, dtype=np.float64)
    return spaces.Box(0.0, SPEED_BOUND_M_S, (1,), np.float64)


def sensor_obs(spec: SensorSpec, data: Any) -> Any:
    """One sensor's observation entry from its rig ``data`` (always a fresh array)."""
    if spec.type is SensorType.LIDAR:
        pts = np.zeros((lidar_max_points(spec), 4), np.float32)
        pts[:len(data)] = data
        return {"points": pts, "count": len(data)}
    if spec.type is SensorType.SPEEDOMETER:
        return np.array([data["speed"]], np.float64)
    return np.array(data)


class RouteEnv(gym.Env):
    """Drive a route (see the module docstring)."""

    metadata = {"render_modes": []}

    def __init__(self, route: RouteSpec | str | None = None,
                 config: EnvConfig | None = None,
                 sensors: list[dict[str, Any]] | None = None) -> None:
        """Args: ``route`` (RouteSpec or suite file; None: :func:`default_route`), ``config``,
        ``sensors`` (CARLA-style sensor dicts; None: the minimal state observation).

        Raises:
            SensorSpecError: an invalid sensor declaration (or a sensor id ``"state"``).
        """
        self.sensor_specs: tuple[SensorSpec, ...] | None = None
        if sensors is not None:
            self.sensor_specs = parse_sensor_specs(sensors)
            if any(s.id == STATE_KEY for s in self.sensor_specs):
                raise SensorSpecError(f"sensor '{STATE_KEY}': the id '{STATE_KEY}' is reserved "
                                      "for the env's state entry; rename the sensor")
        self.config = config or EnvConfig()
        self._route_source = route
        self.world = World(self.config.world)
        n = self.config.route_points
        self.action_space = spaces.Box(low=np.array([0.0, -1.0, 0.0], np.float32),
                                       high=np.array([1.0, 1.0, 1.0], np.float32),
                                       dtype=np.float32)
        state_space = spaces.Dict({
            "speed": spaces.Box(0.0, 100.0, (1,), np.float32),
            "route": spaces.Box(-ROUTE_BOUND, ROUTE_BOUND, (n, 2), np.float32),
            "command": spaces.Discrete(8, start=-1),
            "progress": spaces.Box(0.0, 1.0, (1,), np.float32),
        })
        if self.sensor_specs is None:
            self.observation_space = state_space
        else:
            self.observation_space = spaces.Dict(
                {**{s.id: sensor_space(s) for s in self.sensor_specs}, STATE_KEY: state_space})
        self.rig: SensorRig | None = None
        self.input_data: dict[str, tuple[int, Any]] | None = None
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
        if self.sensor_specs is not None:
            self.rig = SensorRig(self.sensor_specs, self.world.map, spec.weather, spec.daytime,
                                 world_seed)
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
        if self.rig is None or self.sensor_specs is None:
            return self._state_obs(state)
        self.input_data = self.rig.render(state)
        obs = {s.id: sensor_obs(s, self.input_data[s.id][1]) for s in self.sensor_specs}
        obs[STATE_KEY] = self._state_obs(state)
        return obs

    def _state_obs(self, state: WorldState) -> dict:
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
        info = {"route_completion": float(self.criteria.route_completion),
                "route_index": w.route_index, "route_length_m": float(w.route.length_m),
                "t": state.t, "events": tuple(events),
                "status": None if status is None else status.value,
                "collisions": state.collisions}
        if self.input_data is not None:
            info["sensor_frames"] = {k: f for k, (f, _) in self.input_data.items()}
        return info
