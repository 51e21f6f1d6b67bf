"""CARLA Traffic Manager's removal of stuck vehicles, in view of the ego too (world v4).

CARLA's Traffic Manager destroys the autopilot vehicle that has stood still longest once it
has stood for ``BLOCKED_TIME_THRESHOLD`` (90 s), or ``RED_TL_BLOCKED_TIME_THRESHOLD`` (180 s)
when it is at a traffic light, at most one vehicle every ``DELTA_TIME_BETWEEN_DESTRUCTIONS``
(10 s). A vehicle stands still while its speed is at most ``STOPPED_VELOCITY_THRESHOLD``
(0.8 m/s). Sources, carla-simulator/carla: ``LibCarla/source/carla/trafficmanager/
Constants.h`` (namespace ``VehicleRemoval``) and ``ALSM.cpp`` (``ALSM::Update``,
``UpdateIdleTime``, ``IsVehicleStuck``). The rule runs on every tick and knows nothing of the
hero, so it also removes a car that the hero stands beside: it is what ends a standoff
between the hero and a car that waits for it. The hero is not registered with the Traffic
Manager and is never removed; neither are scenario actors here (``BackgroundVehicle.scripted``)
nor parked cars.

Only the vehicle idle longest is tested on a tick, as ``ALSM::Update`` does: while it waits
at a light (180 s), a car idle 90 s elsewhere is not removed. Cars out of sensor range keep
the older despawn of :mod:`harness.world.traffic` as well (``STUCK_REMOVAL_S``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass

from harness.world.junctions import LaneGraph, StopKind

AT_LIGHT_M = 5.0
"""A car whose front bumper is this close to the stop line of a signalised approach, or
past it by less than 0.5 m, is at the light, m (a choice: CARLA's trigger volumes differ
from light to light)."""


@dataclass(frozen=True)
class IdleRemovalRule:
    """When a stuck background car is removed.

    Attributes:
        stopped_speed: a car at or under this speed is idle, m/s
            (``STOPPED_VELOCITY_THRESHOLD``).
        blocked_s: idle this long, away from a light, and the car is removed, s
            (``BLOCKED_TIME_THRESHOLD``).
        at_light_blocked_s: the same for a car at a traffic light, s
            (``RED_TL_BLOCKED_TIME_THRESHOLD``).
        between_removals_s: at least this long between two removals, s
            (``DELTA_TIME_BETWEEN_DESTRUCTIONS``).
    """

    stopped_speed: float = 0.8
    blocked_s: float = 90.0
    at_light_blocked_s: float = 180.0
    between_removals_s: float = 10.0


CARLA_TM = IdleRemovalRule()
"""CARLA's values: ``LibCarla/source/carla/trafficmanager/Constants.h``, ``VehicleRemoval``.
The single-file ``LocalizationStage.cpp`` of 2020 has the same 90 s, 10 s and 0.8 m/s but no
180 s: it restarts a car's idle clock while its light is not green instead. Which of the two
CARLA 0.9.10.1 (the leaderboard's) runs was not pinned down; this is the current source's."""


class IdleRemoval:
    """The idle clocks of the background cars and the removals made.

    Attributes:
        rule: the thresholds. removed: (time s, car id) of every removal, in order.
    """

    def __init__(self, rule: IdleRemovalRule = CARLA_TM) -> None:
        self.rule = rule
        self.removed: list[tuple[float, int]] = []
        self._idle_since: dict[int, float] = {}
        self._last_removal = 0.0  # ALSM::Reset sets elapsed_last_actor_destruction to 0

    def update(self, t: float, cars: Iterable, at_light: Callable[[object], bool]) -> int | None:
        """Advance the idle clocks to time ``t`` (s) and return the id of the car to remove
        now, or None. ``cars`` are the background vehicles (``id``, ``speed``, ``scripted``);
        ``at_light(car)`` says whether the car waits at a traffic light."""
        rule = self.rule
        oldest, oldest_since = None, t
        for car in cars:
            if car.scripted:
                continue
            since = self._idle_since.setdefault(car.id, t)
            if car.speed > rule.stopped_speed:
                since = self._idle_since[car.id] = t
            if oldest is None or since < oldest_since:  # the first of equals, as ALSM
                oldest, oldest_since = car, since
        if oldest is None or t - self._last_removal <= rule.between_removals_s:
            return None
        limit = rule.at_light_blocked_s if at_light(oldest) else rule.blocked_s
        if t - oldest_since < limit:
            return None
        self._last_removal = t
        self.removed.append((t, oldest.id))
        return oldest.id

    def forget(self, ids: Iterable[int]) -> None:
        """Drop the clocks of cars that have left the world."""
        for i in ids:
            self._idle_since.pop(i, None)


def at_light(graph: LaneGraph, car) -> bool:
    """Whether ``car`` (``lane_index``, ``s`` m, ``LENGTH`` m) waits at a traffic light:
    on the approach lane of a signalised junction, its front within :data:`AT_LIGHT_M` of
    the stop line."""
    info = graph.info(car.lane_index)
    rule = info.stop
    if rule is None or rule.kind is not StopKind.LIGHT or info.junction_id is not None:
        return False
    return -0.5 < info.entry_s - car.s - 0.5 * car.LENGTH <= AT_LIGHT_M
