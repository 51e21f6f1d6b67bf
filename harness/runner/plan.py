"""The global plan an agent receives: the dense route in the leaderboard's shape.

``global_plan_world_coord`` is a list of ``(Transform, RoadOption)``, one per dense-route
point (1 m apart); ``global_plan_gps`` is the same points as ``({'lat', 'lon', 'z'},
RoadOption)``, converted with the GNSS sensor's geo-reference so that a GNSS reading
and a plan point agree. :meth:`agents.api.AutonomousAgent.set_global_plan` downsamples
them.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from agents.api import GpsPoint, Location, PlanPoint, Rotation, Transform
from harness.world.layout import DenseRoute, RoadOption

ToGps = Callable[[float, float, float], dict[str, float]]
"""World (x, y, z) m -> ``{'lat': deg, 'lon': deg, 'z': m}``."""


def world_plan(route: DenseRoute) -> list[PlanPoint]:
    """``global_plan_world_coord`` of ``route``: a (Transform, RoadOption) per point."""
    plan = []
    for (x, y), yaw, cmd in zip(route.points.tolist(), route.yaw.tolist(),
                                route.commands.tolist()):
        pose = Transform(Location(float(x), float(y), 0.0), Rotation(yaw=math.degrees(yaw)))
        plan.append((pose, RoadOption(int(cmd))))
    return plan


def gps_plan(world: list[PlanPoint], to_gps: ToGps) -> list[GpsPoint]:
    """``global_plan_gps``: the points of ``world`` converted with ``to_gps``."""
    return [(to_gps(p.location.x, p.location.y, p.location.z), cmd) for p, cmd in world]


def polyline_length(points: tuple[tuple[float, float], ...]) -> float:
    """Length of the polyline through ``points``, m (LB1's keypoint route length)."""
    return float(sum(math.dist(a, b) for a, b in zip(points, points[1:])))
