"""The agent interface, in the shape of CARLA's leaderboard ``AutonomousAgent``.

An agent subclasses :class:`AutonomousAgent`, declares its sensors and returns a
:class:`VehicleControl` from :meth:`AutonomousAgent.run_step`. The runner calls, per route:

1. ``agent = AgentClass()``, then ``agent.setup(path_to_conf_file)``
   (``--agent-config``; ``None`` when not given);
2. ``agent.sensors()`` once, to build the sensor rig;
3. ``agent.set_global_plan(global_plan_gps, global_plan_world_coord)`` with the dense 1 m
   route and its high-level commands; the base class keeps a downsampled copy, as the
   leaderboard does;
4. ``agent.run_step(input_data, timestamp)`` every tick (20 Hz), with
   ``input_data = {sensor_id: (frame, data)}`` and ``timestamp`` the simulation time, s;
5. ``agent.destroy()`` at the end of the route (also after a failure).

Frames: world coordinates are the benchmark's right-handed world frame (x, y ground
plane in m, z up, yaw CCW from +x); sensor declarations use CARLA's ego frame (x
forward, y right, z up, angles in degrees). ``VehicleControl.steer > 0`` steers right.
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.world.control import VehicleControl
from harness.world.layout import RoadOption


class Track(enum.Enum):
    """What an agent may see (the leaderboard's tracks).

    ``SENSORS``: only the sensors it declares (cameras, LiDAR, GNSS, IMU, speed).
    ``PRIVILEGED``: additionally ``input_data["privileged"] = (frame, PrivilegedView)``,
    the ground-truth actor list, the governing light or stop sign and a BEV (see
    ``docs/contracts.md``). It replaces CARLA's ``Track.MAP``.
    """

    SENSORS = "SENSORS"
    PRIVILEGED = "PRIVILEGED"


@dataclass(frozen=True)
class Location:
    """A world point, m (``carla.Location`` in the benchmark's world frame)."""

    x: float
    y: float
    z: float = 0.0

    def distance(self, other: Location) -> float:
        """Euclidean distance to ``other``, m."""
        return math.dist((self.x, self.y, self.z), (other.x, other.y, other.z))


@dataclass(frozen=True)
class Rotation:
    """Angles in degrees (``carla.Rotation``); yaw is CCW from +x in the world frame."""

    pitch: float = 0.0
    yaw: float = 0.0
    roll: float = 0.0


@dataclass(frozen=True)
class Transform:
    """A world pose (``carla.Transform``): where a route point is and which way it runs."""

    location: Location
    rotation: Rotation


PlanPoint = tuple[Transform, RoadOption]
"""One point of ``global_plan_world_coord``."""
GpsPoint = tuple[dict[str, float], RoadOption]
"""One point of ``global_plan_gps``: ``({'lat': deg, 'lon': deg, 'z': m}, command)``."""


def downsample_route(route: list[PlanPoint], sample_factor: float) -> list[int]:
    """Indices of ``route`` to keep, by the leaderboard's rule.

    A point is kept where a lane change starts or continues, where the command changes
    (except right after a lane change), once more than ``sample_factor`` metres were
    travelled since the last kept point, and at the end (leaderboard
    ``utils/route_manipulation.py::downsample_route``).

    Args:
        route: (transform, command) pairs of the dense route.
        sample_factor: the maximum distance between kept points, m.
    """
    lane_changes = (RoadOption.CHANGELANELEFT, RoadOption.CHANGELANERIGHT)
    keep: list[int] = []
    prev = None
    dist = 0.0
    for i, (transform, option) in enumerate(route):
        if option in lane_changes:
            keep.append(i)
            dist = 0.0
        elif option != prev and prev not in lane_changes:
            keep.append(i)
            dist = 0.0
        elif dist > sample_factor:
            keep.append(i)
            dist = 0.0
        elif i == len(route) - 1:
            keep.append(i)
            dist = 0.0
        else:
            dist += transform.location.distance(route[i - 1][0].location)
        prev = option
    return keep


def validate_predictions(predictions: Any) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Check an agent's published predictions and return them as float arrays.

    Args:
        predictions: ``{actor_id: (times, xy)}`` with ``times`` (T,) absolute simulation
            times in s (increasing) and ``xy`` (T, 2) predicted world positions in m.

    Raises:
        ValueError: the structure, a shape or a value is wrong (the message says which).
    """
    if not isinstance(predictions, dict):
        raise ValueError(f"predictions must be a dict, got {type(predictions).__name__}")
    out: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for actor_id, value in predictions.items():
        if isinstance(actor_id, bool) or not isinstance(actor_id, int | np.integer):
            raise ValueError(f"predictions key {actor_id!r} is not an integer actor id")
        if not isinstance(value, tuple | list) or len(value) != 2:
            raise ValueError(f"predictions[{actor_id}] must be a (times, xy) pair")
        times = np.asarray(value[0], dtype=np.float64)
        xy = np.asarray(value[1], dtype=np.float64)
        if times.ndim != 1 or xy.shape != (times.shape[0], 2):
            raise ValueError(f"predictions[{actor_id}]: times {times.shape} and xy {xy.shape}"
                             " must be (T,) and (T, 2)")
        if not (np.isfinite(times).all() and np.isfinite(xy).all()):
            raise ValueError(f"predictions[{actor_id}] holds a NaN or an infinity")
        if times.shape[0] > 1 and not (np.diff(times) > 0).all():
            raise ValueError(f"predictions[{actor_id}]: times must increase")
        out[int(actor_id)] = (times, xy)
    return out


class AutonomousAgent(abc.ABC):
    """Base class of every agent (CARLA ``leaderboard.autoagents.AutonomousAgent``).

    Attributes:
        track: :class:`Track`; set it in :meth:`setup` (default ``SENSORS``).
        predictions: optional, set it in ``run_step`` to publish forecasts of other
            vehicles for the closed-loop prediction metric: ``{actor_id: (times, xy)}``,
            ``times`` (T,) absolute simulation s, ``xy`` (T, 2) world m. The runner reads
            it after every ``run_step`` and clears it (``None``: nothing published).
        plan: optional, the ego's planned trajectory, (T, 2) world positions in m, for
            the ``--record`` video (read every tick, never cleared).
        _global_plan: the downsampled GPS plan (``list[GpsPoint]``), after
            :meth:`set_global_plan`.
        _global_plan_world_coord: the downsampled world plan (``list[PlanPoint]``).
        wallclock_t0: for agents that track their own wall time; the runner leaves it.
    """

    bev_config: Any = None
    """PRIVILEGED track: a ``harness.sensors.privileged.BEVConfig`` to receive the BEV
    map in ``input_data["privileged"][1].bev`` every tick (None: no BEV, cheaper)."""

    PLAN_SAMPLE_M: float = 50.0
    """Maximum spacing of the downsampled plan, m: 50 in leaderboard 1.0 (which this
    benchmark follows); 200 in leaderboard 2.0."""

    def __init__(self) -> None:
        self.track = Track.SENSORS
        self.predictions: dict[int, Any] | None = None
        self.plan: Any = None
        self._global_plan: list[GpsPoint] | None = None
        self._global_plan_world_coord: list[PlanPoint] | None = None
        self.wallclock_t0: float | None = None

    @classmethod
    def validate_setup(cls, path_to_conf_file: str | None) -> None:
        """Check, before any route runs, that :meth:`setup` can succeed with this config
        (e.g. that a checkpoint exists and loads); raise ``ValueError`` with one line if not.

        ``ib-eval`` and ``ib-collect`` call it up front and turn the error into exit code 2.
        The base accepts everything."""
        return None

    def setup(self, path_to_conf_file: str | None) -> None:
        """Load weights and settings; set :attr:`track`. ``path_to_conf_file`` is
        ``--agent-config`` (``None`` when not given). The base does nothing."""
        return None

    def sensors(self) -> list[dict]:
        """The sensor suite, CARLA-style dicts, e.g. ``{'type': 'sensor.camera.rgb',
        'x': 1.3, 'y': 0.0, 'z': 2.3, 'roll': 0.0, 'pitch': 0.0, 'yaw': 0.0,
        'width': 320, 'height': 160, 'fov': 120, 'id': 'rgb'}`` (see ``harness.sensors``)."""
        return []

    @abc.abstractmethod
    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float
                 ) -> VehicleControl:
        """One tick: sensor data in, control out.

        Args:
            input_data: ``{sensor_id: (frame, data)}`` for every declared sensor (plus
                ``"privileged"`` on the privileged track).
            timestamp: simulation time, s.
        """

    def destroy(self) -> None:
        """Release resources at the end of a route. The base does nothing."""
        return None

    def set_global_plan(self, global_plan_gps: list[GpsPoint],
                        global_plan_world_coord: list[PlanPoint]) -> None:
        """Receive the route: the dense 1 m plan with commands; keep a downsampled copy
        (every :attr:`PLAN_SAMPLE_M` m and at every command change), as the leaderboard
        does."""
        ids = downsample_route(global_plan_world_coord, self.PLAN_SAMPLE_M)
        self._global_plan_world_coord = [global_plan_world_coord[i] for i in ids]
        self._global_plan = [global_plan_gps[i] for i in ids]


__all__ = [
    "AutonomousAgent", "GpsPoint", "Location", "PlanPoint", "RoadOption", "Rotation",
    "Track", "Transform", "VehicleControl", "downsample_route", "validate_predictions",
]
