"""A tiny scripted world for closed-loop tests of the privileged agents.

The ego is the benchmark's own :class:`harness.world.ego.EgoVehicle` (the real
dynamics); the other actors follow scripted trajectories; lights and stop signs
sit at arc lengths of a synthetic dense route. The view it hands the agent has
the fields of ``PrivilegedView`` that the agents read.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np
import pytest

from agents.forecast import boxes, boxes_overlap
from harness.world.config import EgoParams
from harness.world.ego import EgoVehicle
from harness.world.layout import DenseRoute, LaneQuery, LightState, RoadOption
from harness.world.state import ActorClass


def straight_route(length: float = 200.0, y: float = 0.0, yaw: float = 0.0,
                   commands=None) -> DenseRoute:
    """A straight 1 m route from the origin along ``yaw``."""
    s = np.arange(0.0, length + 0.5, 1.0)
    pts = np.stack([s * math.cos(yaw), y + s * math.sin(yaw)], -1)
    cmds = np.full(s.shape, int(RoadOption.LANEFOLLOW)) if commands is None else commands(s)
    return DenseRoute(pts, np.full(s.shape, yaw), cmds, tuple(("a", "b", 0) for _ in s),
                      float(s[-1]))


def curved_route(straight: float = 30.0, radius: float = 20.0, angle: float = math.pi / 2,
                 after: float = 60.0, left: bool = True) -> DenseRoute:
    """Straight, then an arc of ``radius`` turning ``angle``, then straight."""
    sgn = 1.0 if left else -1.0
    pts, yaws = [], []
    for s in np.arange(0.0, straight, 1.0):
        pts.append((s, 0.0))
        yaws.append(0.0)
    arc = radius * angle
    for u in np.arange(0.0, arc, 1.0):
        th = u / radius
        pts.append((straight + radius * math.sin(th), sgn * radius * (1 - math.cos(th))))
        yaws.append(sgn * th)
    end = np.array([straight + radius * math.sin(angle), sgn * radius * (1 - math.cos(angle))])
    yaw_end = sgn * angle
    for u in np.arange(0.0, after, 1.0):
        pts.append(tuple(end + u * np.array([math.cos(yaw_end), math.sin(yaw_end)])))
        yaws.append(yaw_end)
    pts = np.array(pts)
    n = len(pts)
    cmds = np.full(n, int(RoadOption.LANEFOLLOW))
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum())
    return DenseRoute(pts, np.array(yaws), cmds, tuple(("a", "b", 0) for _ in range(n)), length)


@dataclass
class ScriptedActor:
    """An actor moving by ``pose(t) -> (x, y, yaw, speed)``."""

    id: int
    cls: int
    pose: Callable[[float], tuple[float, float, float, float]]
    length: float = 4.8
    width: float = 2.0


def linear_actor(id: int, cls: int, x0: float, y0: float, yaw: float, speed: float,
                 start: float = 0.0, length: float = 4.8, width: float = 2.0) -> ScriptedActor:
    """Stands at (x0, y0) until ``start``, then moves at ``speed`` along ``yaw``."""
    def pose(t):
        d = speed * max(t - start, 0.0)
        v = speed if t >= start else 0.0
        return x0 + d * math.cos(yaw), y0 + d * math.sin(yaw), yaw, v
    return ScriptedActor(id, cls, pose, length, width)


@dataclass
class Signal:
    """A light (``state(t)``) or a stop sign (state None) at route arc length ``s``."""

    id: int
    s: float
    state: Callable[[float], LightState] | None = None


class TwoLaneMap:
    """A straight two-lane road along +x: lane 0 at y = 0 (our direction),
    lane 1 at y = +3.5, either same direction or opposite."""

    def __init__(self, opposite: bool = True, width: float = 3.5) -> None:
        self.opposite, self.width = opposite, width

    def lane_at(self, xy, heading=None):
        x, y = float(xy[0]), float(xy[1])
        k = int(round(y / self.width))
        if k not in (0, 1):
            return None
        hd = math.pi if (k == 1 and self.opposite) else 0.0
        lat = y - k * self.width
        return LaneQuery(("a", "b", k), x, lat if hd == 0 else -lat, hd, self.width,
                         abs(lat) <= self.width / 2)

    def speed_limit(self, lane_index):
        return 10.0


@dataclass
class ScriptedWorld:
    """Ego on ``route`` at 20 Hz among scripted actors and signals."""

    route: DenseRoute
    actors: list[ScriptedActor] = field(default_factory=list)
    signals: list[Signal] = field(default_factory=list)
    ego_speed: float = 0.0
    ego_s: float = 0.0
    town_map: object = None
    dt: float = 0.05

    def __post_init__(self) -> None:
        i = int(self.ego_s)
        p, yaw = self.route.points[i], float(self.route.yaw[i])
        self.ego = EgoVehicle(EgoParams(), p[0], p[1], yaw, self.ego_speed)
        self.t = 0.0
        self.frame = 0
        seg = np.hypot(*np.diff(self.route.points, axis=0).T)
        self._s = np.concatenate([[0.0], np.cumsum(seg)])
        self.collisions: list[int] = []
        self.log: list[tuple[float, float, float, float]] = []  # t, s, speed, lateral

    def ego_s_lat(self) -> tuple[float, float]:
        p = self.route.points
        d = np.hypot(p[:, 0] - self.ego.x, p[:, 1] - self.ego.y)
        i = int(d.argmin())
        yaw = self.route.yaw[i]
        dx, dy = self.ego.x - p[i, 0], self.ego.y - p[i, 1]
        return (self._s[i] + dx * math.cos(yaw) + dy * math.sin(yaw),
                -dx * math.sin(yaw) + dy * math.cos(yaw))

    def objects(self):
        poses = [a.pose(self.t) for a in self.actors]
        arr = np.array(poses, float).reshape(-1, 4)
        return SimpleNamespace(
            ids=np.array([a.id for a in self.actors], np.int64),
            cls=np.array([a.cls for a in self.actors], np.int8),
            x=arr[:, 0], y=arr[:, 1], yaw=arr[:, 2], speed=arr[:, 3],
            vx=arr[:, 3] * np.cos(arr[:, 2]), vy=arr[:, 3] * np.sin(arr[:, 2]),
            length=np.array([a.length for a in self.actors], float),
            width=np.array([a.width for a in self.actors], float),
            height=np.full(len(self.actors), 1.5))

    def hazard(self):
        s_ego, _ = self.ego_s_lat()
        for sig in sorted(self.signals, key=lambda g: g.s):
            d = sig.s - s_ego  # from the ego centre
            if d > 0.5 * self.ego.params.length - 0.5:
                kind = "traffic_light" if sig.state is not None else "stop_sign"
                state = sig.state(self.t) if sig.state is not None else None
                return SimpleNamespace(kind=kind, id=sig.id, state=state, distance=d)
        return None

    def view(self):
        e = self.ego.state(("a", "b", 0))
        return SimpleNamespace(frame=self.frame, t=self.t, ego=e, objects=self.objects(),
                               hazard=self.hazard(), bev=None, route=self.route,
                               town=None)

    def step(self, agent) -> None:
        view = self.view()
        control = agent.run_step({"privileged": (self.frame, view)}, self.t)
        self.ego.apply(control, self.dt)
        self.t += self.dt
        self.frame += 1
        s, lat = self.ego_s_lat()
        self.log.append((self.t, s, self.ego.speed, lat))
        if self.actors:
            o = self.objects()
            eb = boxes(self.ego.x, self.ego.y, self.ego.yaw, self.ego.params.length,
                       self.ego.params.width)
            hit = boxes_overlap(eb, boxes(o.x, o.y, o.yaw, o.length, o.width))
            self.collisions.extend(int(i) for i in o.ids[hit])

    def run(self, agent, seconds: float, until: Callable | None = None) -> None:
        for _ in range(int(round(seconds / self.dt))):
            self.step(agent)
            if until is not None and until(self):
                break


@pytest.fixture
def world_kit():
    """The scripted-world toolkit."""
    return SimpleNamespace(ScriptedWorld=ScriptedWorld, ScriptedActor=ScriptedActor,
                           Signal=Signal, straight=straight_route,
                           curved=curved_route, actor=linear_actor, TwoLaneMap=TwoLaneMap,
                           ActorClass=ActorClass, LightState=LightState)
