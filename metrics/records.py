"""The records that cross from the harness into metrics.

Metrics read these records only, never the simulator. The harness builds them
(criteria emit :class:`Event`, the runner assembles :class:`RouteResult`), and
the JSON/CSV edge in :mod:`metrics.io` serialises them. Nothing is ever parsed
back out of a human-readable message.

Units are SI; times are simulation seconds unless a name says ``system``.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from typing import Any


class EventKind(enum.Enum):
    """Infraction and termination kinds, one per CARLA ``TrafficEventType``.

    The value is the leaderboard JSON key of ``infractions`` (metrics spec §1.1).
    """

    COLLISION_PEDESTRIAN = "collisions_pedestrian"
    COLLISION_VEHICLE = "collisions_vehicle"
    COLLISION_LAYOUT = "collisions_layout"
    RED_LIGHT = "red_light"
    STOP = "stop_infraction"
    OUTSIDE_ROUTE_LANES = "outside_route_lanes"
    ROUTE_DEVIATION = "route_dev"
    VEHICLE_BLOCKED = "vehicle_blocked"
    ROUTE_TIMEOUT = "route_timeout"
    MIN_SPEED = "min_speed_infractions"
    SCENARIO_TIMEOUT = "scenario_timeouts"
    YIELD_EMERGENCY = "yield_emergency_vehicle_infractions"


class ActorKind(enum.Enum):
    """What the other party of an event is (collisions)."""

    VEHICLE = "vehicle"
    PEDESTRIAN = "pedestrian"
    LAYOUT = "layout"  # parked car, curb, building: anything static


class RouteStatus(enum.Enum):
    """A route record's status; the value is CARLA's exact text."""

    COMPLETED = "Completed"
    PERFECT = "Perfect"  # LB2 only: completed with no infraction
    FAILED = "Failed"
    AGENT_CRASHED = "Failed - Agent crashed"
    AGENT_TIMED_OUT = "Failed - Agent timed out"
    AGENT_BLOCKED = "Failed - Agent got blocked"
    ROUTE_DEVIATION = "Failed - Agent deviated from the route"
    AGENT_SETUP_FAILED = "Failed - Agent couldn't be set up"
    SIMULATION_CRASHED = "Failed - Simulation crashed"
    # The route-timeout criterion ends the route with this status in LB1
    # (``failure_message = "Agent timed out"`` on the route timeout node).

    @property
    def failed(self) -> bool:
        return self.value.startswith("Failed")


@dataclass(frozen=True)
class Event:
    """One infraction or terminal event emitted by a criterion.

    Attributes:
        kind: what happened.
        t: simulation time of the event, s.
        location: world (x, y, z) in m where it happened.
        other_id: id of the other actor (collisions; the light or stop sign id
            for RED_LIGHT / STOP), or None.
        other_class: the other party's kind for collisions, else None.
        value: a percentage for percentage kinds (OUTSIDE_ROUTE_LANES,
            MIN_SPEED, ROUTE_DEVIATION's off-route share), else None.
        detail: extra numbers for the message (e.g. ``{"speed": 4.2}``); never
            used for scoring.
    """

    kind: EventKind
    t: float
    location: tuple[float, float, float]
    other_id: int | None = None
    other_class: ActorKind | None = None
    value: float | None = None
    detail: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class RouteResult:
    """Everything metrics need to know about one route record.

    Attributes:
        route_id: the suite's route id (a string such as ``"3"``).
        repetition: 0-based repetition index.
        status: the record's status.
        events: every event of the route, in time order.
        route_completion: RC, percent in [0, 100].
        route_length_m: length of the dense route, m.
        duration_game_s: simulated time, s.
        duration_system_s: wall time, s (excluded from determinism checks).
        town, weather, daytime: the route's conditions.
        scenario_count: scenario events placed on the route.
        extras: the extra metrics CARLA lacks (mean speed, stopped time,
            comfort and prediction samples); see :mod:`metrics.extras`.
    """

    route_id: str
    repetition: int
    status: RouteStatus
    events: tuple[Event, ...]
    route_completion: float
    route_length_m: float
    duration_game_s: float
    duration_system_s: float
    town: str
    weather: str
    daytime: str
    extras: dict[str, Any] = field(default_factory=dict)

    def reproducible_part(self) -> RouteResult:
        """The record without what says how and where it was driven: the wall times
        (``duration_system_s`` set to 0, the ``extras["wall_*"]`` keys) and the CPU kernels
        (``extras["kernels"]``). Two runs of a record on one machine's kernels give equal
        parts (docs/results.md, "Determinism")."""
        extras = {k: v for k, v in self.extras.items()
                  if not k.startswith("wall_") and k != "kernels"}
        return dataclasses.replace(self, duration_system_s=0.0, extras=extras)

    @property
    def km_driven(self) -> float:
        """RC/100 x L/1000: the result_parser's km driven (metrics spec §1.6)."""
        return self.route_completion / 100.0 * self.route_length_m / 1000.0

    @property
    def record_name(self) -> str:
        """LB2-style record name: ``RouteScenario_<id>_rep<k>``."""
        return f"RouteScenario_{self.route_id}_rep{self.repetition}"
