"""harness/criteria: CARLA's infraction and termination monitors (metrics spec §2).

``RouteCriteria(profile, route, town_map, route_spec)`` runs them per tick; the events
are :class:`metrics.records.Event` records, the end state a :class:`RouteStatus`.
"""

from harness.criteria.suite import RouteCriteria
from metrics.records import Event, EventKind, RouteStatus

__all__ = ["Event", "EventKind", "RouteCriteria", "RouteStatus"]
