"""Unit tests of agents/detour.py: when a detour is planned, and where to."""

import math
from types import SimpleNamespace

import numpy as np

from agents.detour import DetourPlanner
from agents.planning import EXPERT
from agents.route_geometry import RouteGeometry
from agents.scene import ActorHistory, EgoPose, Hazard, HazardKind, Scene
from harness.world.layout import DenseRoute, LaneQuery, LightState, RoadOption
from harness.world.state import ActorClass


class _Map:
    """Lane 0 at y = 0 along +x; lane 1 at y = 3.5, same or opposite direction."""

    def __init__(self, opposite):
        self.opposite = opposite

    def lane_at(self, xy, heading=None):
        k = int(round(float(xy[1]) / 3.5))
        if k not in (0, 1):
            return None
        hd = math.pi if (k and self.opposite) else 0.0
        lat = float(xy[1]) - 3.5 * k
        return LaneQuery(("a", "b", k), float(xy[0]), lat, hd, 3.5, abs(lat) <= 1.75)


def _setup(opposite=True, junction_at=None, hazard=None, extra=()):
    n = 200
    cmds = np.full(n, int(RoadOption.LANEFOLLOW))
    if junction_at is not None:
        cmds[junction_at:junction_at + 15] = int(RoadOption.STRAIGHT)
    route = DenseRoute(np.stack([np.arange(n, dtype=float), np.zeros(n)], -1), np.zeros(n),
                       cmds, tuple(("a", "b", 0) for _ in range(n)), float(n - 1))
    rows = [(1, int(ActorClass.PARKED), 40.0, 0.0, 0.0, 0.0), *extra]
    a = np.array(rows, float)
    objs = SimpleNamespace(ids=a[:, 0].astype(int), cls=a[:, 1].astype(int), x=a[:, 2],
                           y=a[:, 3], yaw=a[:, 4], speed=a[:, 5], length=np.full(len(a), 4.6),
                           width=np.full(len(a), 2.0))
    scene = Scene(0.0, EgoPose(20.0, 0.0, 0.0, 5.0), objs, hazard, 8.0, _Map(opposite))
    actors = ActorHistory().update(scene)
    return DetourPlanner(EXPERT, RouteGeometry.from_dense(route)), scene, actors


def test_detour_to_the_left_lane_past_the_obstacle():
    d, scene, actors = _setup(opposite=False)
    off = d.update(scene, 20.0, actors, None)
    assert off is not None and off.offset == 3.5
    # ~90 % shifted when the ego's front reaches the obstacle's rear (no clip: ego
    # 2.1 m and obstacle 2 m wide in 3.5 m lanes), back only once past it
    assert off.at(40.0 - 2.3 - 2.45) >= 0.85 * 3.5
    assert off.s2 >= 40.0 + 2.3 + 2.45
    assert d.passing(1)
    # kept until passed, then dropped
    assert d.update(scene, 30.0, actors, off) is off
    assert d.update(scene, off.s3 + 1.0, actors, off) is None


def test_no_detour_near_a_junction_or_a_light_or_into_traffic():
    d, scene, actors = _setup(junction_at=50)
    assert d.update(scene, 20.0, actors, None) is None
    red = Hazard(HazardKind.TRAFFIC_LIGHT, 2, LightState.RED, 30.0)
    d, scene, actors = _setup(hazard=red)
    assert d.update(scene, 20.0, actors, None) is None
    oncoming = [(2, int(ActorClass.VEHICLE), 90.0, 3.5, math.pi, 8.0)]
    d, scene, actors = _setup(extra=oncoming)
    assert d.update(scene, 20.0, actors, None) is None
    d, scene, actors = _setup()  # the same road without the oncoming car
    assert d.update(scene, 20.0, actors, None) is not None
