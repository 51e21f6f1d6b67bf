"""What the privileged planners see in one tick, and the actor history.

:class:`Scene` is built from the runner's ``PrivilegedView`` (see
``docs/contracts.md``) by :func:`scene_from_view`, or by hand in tests. The
:class:`ActorHistory` keeps the previous tick of every actor id to estimate yaw
rates and accelerations (the privileged actor list gives poses and speeds
only).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.forecast import boxes
from harness.world.geometry import wrap_angle
from harness.world.state import ActorClass

HAZARD_FROM_CENTRE = True
"""``PrivilegedView.hazard.distance`` is measured from the ego's box centre."""


class HazardKind(enum.Enum):
    """The kind of the governing signal ahead."""

    TRAFFIC_LIGHT = "traffic_light"
    STOP_SIGN = "stop_sign"


@dataclass(frozen=True)
class Hazard:
    """The nearest governing light or stop sign on the ego's lane and route.

    Attributes:
        kind: light or stop sign.
        id: its id in the town.
        state: the light state (None for stop signs).
        distance: from the ego's front bumper to the stop line along the
            route, m (negative once past it).
    """

    kind: HazardKind
    id: int
    state: Any
    distance: float


@dataclass(frozen=True)
class EgoPose:
    """The ego as the planner needs it: box centre (m), yaw (rad CCW), speed
    (m/s), box length and width (m)."""

    x: float
    y: float
    yaw: float
    speed: float
    length: float = 4.9
    width: float = 2.1


@dataclass(frozen=True)
class Scene:
    """One tick's input to :class:`agents.planning.Planner`.

    Attributes:
        t: simulation time, s.
        ego: the ego.
        objects: the actor list: an object with (N,) arrays ``ids`` (or ``id``),
            ``cls``, ``x``, ``y``, ``yaw``, ``speed``, ``length``, ``width``
            (an ``ObjectList`` or an ``ActorTable``).
        hazard: the governing light / stop sign ahead, or None.
        speed_limit: the ego lane's limit, m/s, or None (use the default).
        town_map: the town's map (for lane queries of detours), or None.
    """

    t: float
    ego: EgoPose
    objects: Any
    hazard: Hazard | None = None
    speed_limit: float | None = None
    town_map: Any = None


@dataclass(frozen=True)
class Actors:
    """Actors with estimated yaw rates and accelerations, arrays of shape (N,).

    Attributes:
        id, cls: ids and ActorClass values.
        x, y, yaw, speed, length, width: poses (m, rad), speed (m/s) and extents.
        yaw_rate: rad/s, from the last two ticks (0 for a new id).
        accel: m/s^2, from the last two ticks, smoothed (0 for a new id).
        still_for: how long the actor has been at speed < 0.1 m/s, s.
    """

    id: np.ndarray
    cls: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray
    length: np.ndarray
    width: np.ndarray
    yaw_rate: np.ndarray
    accel: np.ndarray
    still_for: np.ndarray

    def __len__(self) -> int:
        return int(self.id.shape[0])

    def take(self, idx: np.ndarray) -> Actors:
        """The actors at indices ``idx``."""
        return Actors(**{k: getattr(self, k)[idx] for k in self.__dataclass_fields__})

    def within(self, x: float, y: float, radius: float) -> Actors:
        """The actors whose centre is within ``radius`` m of (x, y)."""
        keep = np.hypot(self.x - x, self.y - y) <= radius
        return self.take(np.nonzero(keep)[0])

    def boxes(self) -> np.ndarray:
        """(N, 5) current boxes ``[x, y, yaw, length, width]``."""
        return boxes(self.x, self.y, self.yaw, self.length, self.width)


class ActorHistory:
    """Per-id memory of the last tick (vectorised by sorted ids)."""

    def __init__(self, accel_smoothing: float = 0.5) -> None:
        self.alpha = accel_smoothing
        self._t: float | None = None
        self._ids = np.zeros(0, np.int64)
        self._yaw = np.zeros(0)
        self._speed = np.zeros(0)
        self._accel = np.zeros(0)
        self._still = np.zeros(0)

    def update(self, scene: Scene, radius: float | None = None) -> Actors:
        """Read ``scene.objects`` (only those within ``radius`` m of the ego, if
        given) and return them with rates estimated. An actor that leaves the
        radius is forgotten (its rates restart from 0 when it comes back)."""
        o = scene.objects
        ids = np.asarray(o.ids if hasattr(o, "ids") else o.id, np.int64)
        x, y = np.asarray(o.x, float), np.asarray(o.y, float)
        sel = slice(None)
        if radius is not None:
            sel = np.flatnonzero((np.abs(x - scene.ego.x) <= radius)
                                 & (np.abs(y - scene.ego.y) <= radius))
        ids, x, y = ids[sel], x[sel], y[sel]
        yaw = np.asarray(o.yaw, float)[sel]
        speed = np.asarray(o.speed, float)[sel]
        n = ids.shape[0]
        yaw_rate, accel, still = np.zeros(n), np.zeros(n), np.zeros(n)
        dt = scene.t - self._t if self._t is not None else 0.0
        if dt > 1e-6 and self._ids.size and n:
            order = np.argsort(self._ids)
            sid = self._ids[order]
            pos = np.clip(np.searchsorted(sid, ids), 0, sid.size - 1)
            known = sid[pos] == ids
            j = order[pos[known]]
            yaw_rate[known] = wrap_angle(yaw[known] - self._yaw[j]) / dt
            raw = (speed[known] - self._speed[j]) / dt
            accel[known] = self.alpha * raw + (1 - self.alpha) * self._accel[j]
            still[known] = self._still[j]
        moving = speed >= 0.1
        still = np.where(moving, 0.0, still + max(dt, 0.0))
        cls = np.asarray(o.cls, int)[sel]
        if hasattr(o, "vx") and hasattr(o, "vy"):
            # Pedestrians: move along their velocity, whatever their box yaw.
            walk = (cls == ActorClass.PEDESTRIAN) & moving
            if walk.any():
                vx, vy = np.asarray(o.vx, float)[sel], np.asarray(o.vy, float)[sel]
                yaw = np.where(walk, np.arctan2(vy, vx), yaw)
        self._t, self._ids, self._yaw, self._speed = scene.t, ids, yaw, speed
        self._accel, self._still = accel, still
        return Actors(id=ids, cls=cls, x=x, y=y, yaw=yaw, speed=speed,
                      length=np.asarray(o.length, float)[sel],
                      width=np.asarray(o.width, float)[sel],
                      yaw_rate=yaw_rate, accel=np.clip(accel, -8.0, 4.0), still_for=still)


def hazard_kind(kind: Any) -> HazardKind:
    """Map the view's hazard kind (an enum or a string) to :class:`HazardKind`."""
    if isinstance(kind, HazardKind):
        return kind
    text = str(getattr(kind, "value", kind)).lower()
    return HazardKind.STOP_SIGN if "stop" in text else HazardKind.TRAFFIC_LIGHT


def scene_from_view(view: Any, t: float, town_map: Any = None,
                    hazard_from_centre: bool = HAZARD_FROM_CENTRE) -> Scene:
    """Build a :class:`Scene` from the runner's ``PrivilegedView``.

    Args:
        view: the view (``ego``, ``objects``, ``hazard``, ``route``).
        t: simulation time, s.
        town_map: the town's map, for the speed limit and detour lane checks.
        hazard_from_centre: whether ``view.hazard.distance`` is measured from
            the ego's centre (converted to the front bumper here).
    """
    e = view.ego
    ego = EgoPose(float(e.x), float(e.y), float(e.yaw), float(e.speed),
                  float(e.length), float(e.width))
    hz = None
    if view.hazard is not None:
        d = float(view.hazard.distance)
        if hazard_from_centre:
            d -= 0.5 * ego.length
        hz = Hazard(hazard_kind(view.hazard.kind), int(view.hazard.id), view.hazard.state, d)
    limit = None
    if town_map is not None and getattr(e, "lane_index", None) is not None:
        limit = float(town_map.speed_limit(e.lane_index))
    return Scene(t=float(t), ego=ego, objects=view.objects, hazard=hz, speed_limit=limit,
                 town_map=town_map)
