"""CollisionTest: counted ego collisions, de-duplicated per profile (metrics spec §2.7).

The world reports every contact of the tick (``WorldState.collisions``), like CARLA's
collision sensor, which fires on every frame of a contact. A contact is ignored when

* its other actor is the last counted one and less than ``same_id_window_s`` of game
  time has passed since the last counted collision;
* the ego is within ``radius_m`` of a remembered collision location (LB1: any of the
  remembered ones, 2-D; LB2: the last one, 3-D);
* the ego is slower than ``min_ego_speed_mps`` (LB2: "the collision isn't its fault").

Otherwise it is counted: the ego location is remembered, the time stored and, unless it
is map geometry (CARLA's id 0, see ``static_sets_last_id``), the other id becomes the
last id. After the contacts, CARLA's per-tick bookkeeping drops remembered locations
farther than ``forget_radius_m`` and the last id once ``same_id_window_s`` has passed.

Our map geometry (curbs, walls, buildings) are layout contacts whose id is not in the
actor table; parked cars are actors and keep their ids. The event location is the ego
location, as in CARLA.
"""

from __future__ import annotations

import math

import numpy as np

from harness.criteria.base import Criterion, Tick
from harness.world.state import Collision
from metrics.profiles import LB1_CRITERIA, CollisionThresholds
from metrics.records import ActorKind, Event, EventKind

_EVENT_KIND = {
    ActorKind.VEHICLE: EventKind.COLLISION_VEHICLE,
    ActorKind.PEDESTRIAN: EventKind.COLLISION_PEDESTRIAN,
    ActorKind.LAYOUT: EventKind.COLLISION_LAYOUT,
}

Location = tuple[float, float, float]


class CollisionTest(Criterion):
    """Collision counting with LB1 or LB2 de-duplication (never ends the route)."""

    def __init__(self, thresholds: CollisionThresholds = LB1_CRITERIA.collision):
        self._c = thresholds
        self._spots: list[Location] = []
        self._last_id: int | None = None
        self._last_time = -math.inf

    def update(self, tick: Tick) -> list[Event]:
        events = []
        for contact in tick.state.collisions:
            event = self._count(contact, tick)
            if event is not None:
                events.append(event)
        self._bookkeeping(tick)
        return events

    def _distance(self, a: Location, b: Location) -> float:
        if self._c.distance_3d:
            return math.dist(a, b)
        return math.hypot(a[0] - b[0], a[1] - b[1])

    def _count(self, contact: Collision, tick: Tick) -> Event | None:
        c = self._c
        here = tick.location
        if self._last_id is not None and contact.other_id == self._last_id:
            return None
        if any(self._distance(here, spot) <= c.radius_m for spot in self._spots):
            return None
        if contact.ego_speed < c.min_ego_speed_mps:
            return None
        self._last_time = tick.t
        if c.remember_all_locations:
            self._spots.append(here)
        else:
            self._spots = [here]
        if c.static_sets_last_id or not _is_map_geometry(contact, tick):
            self._last_id = int(contact.other_id)
        return Event(
            kind=_EVENT_KIND[contact.other_kind],
            t=tick.t,
            location=here,
            other_id=int(contact.other_id),
            other_class=contact.other_kind,
        )

    def _bookkeeping(self, tick: Tick) -> None:
        here = tick.location
        limit = self._c.forget_radius_m
        self._spots = [s for s in self._spots if self._distance(here, s) <= limit]
        if self._last_id is not None and tick.t - self._last_time > self._c.same_id_window_s:
            self._last_id = None


def _is_map_geometry(contact: Collision, tick: Tick) -> bool:
    """A layout contact with no actor behind it (CARLA's static world, id 0)."""
    if contact.other_kind is not ActorKind.LAYOUT:
        return False
    return not bool(np.any(tick.state.actors.id == contact.other_id))
