"""RouteSpec: one route of a suite, as the validating loader builds it.

A RouteSpec is built only by :func:`routes.load.load_suite` (or the loader of a
single route file). Everything downstream takes it as given.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

WEATHERS = ("Cloudy", "Wet", "WetCloudy", "MidRain", "SoftRain", "HardRain")
"""The six Longest6 weathers (metrics spec §4.1). ``ClearNoon`` style suites use
``Clear`` in addition."""
DAYTIMES = ("Night", "Twilight", "Dawn", "Sunset", "Morning", "Noon")
"""The six Longest6 daylights."""
ALL_WEATHERS = ("Clear",) + WEATHERS


@dataclass(frozen=True)
class ScenarioSpec:
    """A scenario event placed along a route.

    Attributes:
        kind: the scenario type name, e.g. ``"leading_brake"``,
            ``"pedestrian_behind_parked"``, ``"pedestrian_in_turn"``,
            ``"lane_obstacle"``, ``"red_light_runner"``,
            ``"unsignalised_crossing"`` (CARLA Scenarios 1-10 analogues).
        trigger_s: arc length along the dense route, m, at which it triggers.
        params: kind-specific numbers (speeds, distances), JSON-safe.
    """

    kind: str
    trigger_s: float
    params: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RouteSpec:
    """One route of a suite.

    Attributes:
        route_id: unique id within the suite (string, like CARLA's).
        town: a town name, ``town01`` ... ``town10``.
        keypoints: (K, 2) world (x, y) keypoints in m, K >= 2, as a tuple of pairs.
        weather: one of :data:`ALL_WEATHERS`.
        daytime: one of :data:`DAYTIMES`.
        traffic_density: 0 (empty) to 1 (a vehicle at every spawn point).
        pedestrian_density: 0 to 1.
        scenarios: scenario events along the route.
        profile: scoring profile name (``lb1``, ``longest6``, ``lb2``, ``lb21``).
        seed: the route's base seed; repetition k uses ``seed + k``.
    """

    route_id: str
    town: str
    keypoints: tuple[tuple[float, float], ...]
    weather: str = "Clear"
    daytime: str = "Noon"
    traffic_density: float = 0.5
    pedestrian_density: float = 0.5
    scenarios: tuple[ScenarioSpec, ...] = ()
    profile: str = "lb1"
    seed: int = 0
