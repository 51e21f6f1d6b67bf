"""WorldState: a frozen snapshot of the world after a tick.

It holds no highway-env objects, so sensors, criteria and privileged agents
never reach into the simulator. Frame: see :mod:`harness.world.layout`.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from harness.world.layout import LaneIndex, LightState
from metrics.records import ActorKind


class ActorClass(enum.IntEnum):
    """Class of an actor in the actor table."""

    VEHICLE = 0  # moving background vehicle
    PEDESTRIAN = 1
    PARKED = 2  # static parked car (a layout obstacle for collisions)
    BICYCLE = 3  # scenario cyclists (treated as vehicles for collisions)


@dataclass(frozen=True)
class EgoState:
    """The ego vehicle.

    Attributes:
        x, y, z: rear-axle-independent box centre, m.
        yaw: heading, rad (CCW from +x).
        speed: forward speed, m/s, >= 0.
        acceleration: longitudinal acceleration, m/s^2.
        yaw_rate: rad/s (CCW positive).
        lateral_acceleration: m/s^2 (left positive).
        steer_angle: front wheel angle, rad (left positive).
        length, width, height: box extent, m.
        lane_index: the lane the ego is on (closest lane), or None.
    """

    x: float
    y: float
    z: float
    yaw: float
    speed: float
    acceleration: float
    yaw_rate: float
    lateral_acceleration: float
    steer_angle: float
    length: float
    width: float
    height: float
    lane_index: LaneIndex | None


@dataclass(frozen=True)
class ActorTable:
    """Every actor except the ego, as parallel arrays of shape (N,).

    Attributes:
        id: int64 unique ids (stable over a route).
        cls: int8 :class:`ActorClass` values.
        x, y, z: box centre, m (z is the centre height, i.e. height / 2).
        yaw: rad; speed: m/s; vx, vy: world velocity, m/s.
        length, width, height: box extent, m.
    """

    id: np.ndarray
    cls: np.ndarray
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    length: np.ndarray
    width: np.ndarray
    height: np.ndarray

    def __len__(self) -> int:
        return int(self.id.shape[0])

    @classmethod
    def empty(cls) -> ActorTable:
        f = np.zeros(0)
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int8), *([f] * 10))


@dataclass(frozen=True)
class Collision:
    """A collision of the ego during the last tick, as the world detected it.

    Attributes:
        other_id: the other actor's id (a layout element id for curbs/buildings).
        other_kind: vehicle, pedestrian or layout (parked cars are layout).
        location: (x, y, z) contact point estimate, m.
        ego_speed: ego speed at contact, m/s.
        other_speed: the other's speed at contact, m/s.
    """

    other_id: int
    other_kind: ActorKind
    location: tuple[float, float, float]
    ego_speed: float
    other_speed: float


@dataclass(frozen=True)
class WorldState:
    """The world after a tick.

    Attributes:
        t: simulation time, s. frame: tick count since reset.
        ego: the ego vehicle.
        actors: all other actors (background vehicles, pedestrians, parked cars).
        lights: traffic light id -> state (every light of the town).
        collisions: ego collisions that happened during the last tick.
        town: the town name (the static map is ``harness.world.towns.get(town)``).
    """

    t: float
    frame: int
    ego: EgoState
    actors: ActorTable
    lights: dict[int, LightState]
    collisions: tuple[Collision, ...]
    town: str
