"""A scripted world for the criteria tests: a tiny straight town and hand-made states.

The town is a two-way road along x, lane width 3.5 m, right-hand traffic:

    eastbound (y = -1.75): ("a","b",0) x 0..100 -> ("b","c",0) 100..110 -> ("c","d",0) 110..300
    westbound (y = +1.75): ("d","c",0) 300..110 -> ("c","b",0) 110..100 -> ("b","a",0) 100..0

with a junction box at 100 <= x <= 110 (id 1). FakeTown implements the TownMap methods
the criteria call (docs/contracts.md): lane_at, in_junction, lane, successors,
speed_limit, traffic_lights, stop_signs.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from harness.criteria.base import Tick
from harness.world.layout import DenseRoute, LaneQuery
from harness.world.state import ActorClass, ActorTable, EgoState, WorldState

W = 3.5  # lane width, m
EAST_Y = -1.75
WEST_Y = 1.75
AB, BC, CD = ("a", "b", 0), ("b", "c", 0), ("c", "d", 0)
DC, CB, BA = ("d", "c", 0), ("c", "b", 0), ("b", "a", 0)


class FakeLane:
    """A straight lane from p0 to p1 (the highway-env AbstractLane methods used)."""

    def __init__(self, p0, p1, width=W):
        self.p0 = np.asarray(p0, float)
        self.p1 = np.asarray(p1, float)
        self.length = float(np.hypot(*(self.p1 - self.p0)))
        self.d = (self.p1 - self.p0) / self.length
        self.n = np.array([-self.d[1], self.d[0]])  # left normal
        self.width = width

    def position(self, s, r):
        return self.p0 + s * self.d + r * self.n

    def heading_at(self, s):
        return math.atan2(self.d[1], self.d[0])

    def width_at(self, s):
        return self.width

    def local(self, xy):
        v = np.asarray(xy, float) - self.p0
        return float(v @ self.d), float(v @ self.n)


class FakeTown:
    """The scripted town; ``traffic_lights`` and ``stop_signs`` are given."""

    def __init__(self, traffic_lights=(), stop_signs=(), speed_limit=10.0):
        self.lanes = {
            AB: FakeLane((0, EAST_Y), (100, EAST_Y)),
            BC: FakeLane((100, EAST_Y), (110, EAST_Y)),
            CD: FakeLane((110, EAST_Y), (300, EAST_Y)),
            DC: FakeLane((300, WEST_Y), (110, WEST_Y)),
            CB: FakeLane((110, WEST_Y), (100, WEST_Y)),
            BA: FakeLane((100, WEST_Y), (0, WEST_Y)),
        }
        self.succ = {AB: (BC,), BC: (CD,), CD: (), DC: (CB,), CB: (BA,), BA: ()}
        self.traffic_lights = tuple(traffic_lights)
        self.stop_signs = tuple(stop_signs)
        self._limit = speed_limit
        self.calls = 0  # lane_at calls, to check the per-tick cost

    def lane(self, lane_index):
        return self.lanes[tuple(lane_index)]

    def successors(self, lane_index):
        return self.succ[tuple(lane_index)]

    def speed_limit(self, lane_index):
        return self._limit

    def in_junction(self, xy):
        x, y = float(xy[0]), float(xy[1])
        return 1 if 100.0 <= x <= 110.0 and abs(y) <= W else None

    def lane_at(self, xy, heading=None):
        self.calls += 1
        best = None
        for index, lane in self.lanes.items():
            s, r = lane.local(xy)
            over = max(0.0, -s, s - lane.length)
            d = math.hypot(r, over)
            if best is None or d < best[0]:
                best = (d, index, s, r, lane)
        _, index, s, r, lane = best
        on = abs(r) <= lane.width / 2 and 0.0 <= s <= lane.length
        return LaneQuery(index, s, r, lane.heading_at(s), lane.width, on)


def make_route(length=100.0, y=EAST_Y, step=1.0):
    """An eastbound dense route from x=0 to x=length at ``y`` (points every ``step`` m,
    the last one at ``length``)."""
    xs = np.arange(0.0, length, step)
    xs = np.append(xs, length)
    pts = np.stack([xs, np.full_like(xs, y)], axis=1)
    lanes = tuple(AB if x < 100 else BC if x < 110 else CD for x in xs)
    return DenseRoute(
        points=pts,
        yaw=np.zeros(len(xs)),
        commands=np.full(len(xs), 4),
        lane_indices=lanes,
        length_m=float(length),
    )


def make_actors(speeds=(), cls=ActorClass.VEHICLE):
    """An actor table with one actor per speed (all of class ``cls``)."""
    n = len(speeds)
    if n == 0:
        return ActorTable.empty()
    z = np.zeros(n)
    return ActorTable(
        id=np.arange(100, 100 + n, dtype=np.int64),
        cls=np.full(n, int(cls), np.int8),
        x=z + 500.0, y=z, z=z + 0.75, yaw=z, speed=np.asarray(speeds, float),
        vx=np.asarray(speeds, float), vy=z, length=z + 4.5, width=z + 2.0, height=z + 1.5,
    )


def make_state(t, x, y=EAST_Y, yaw=0.0, speed=10.0, collisions=(), lights=None,
               actors=None, z=0.0, length=4.9):
    """A WorldState with the ego at (x, y, z), heading ``yaw``."""
    ego = EgoState(
        x=float(x), y=float(y), z=float(z), yaw=float(yaw), speed=float(speed),
        acceleration=0.0, yaw_rate=0.0, lateral_acceleration=0.0, steer_angle=0.0,
        length=length, width=2.1, height=1.5, lane_index=None,
    )
    return WorldState(
        t=float(t), frame=int(round(t * 20)), ego=ego,
        actors=actors if actors is not None else ActorTable.empty(),
        lights=dict(lights or {}), collisions=tuple(collisions), town="fake",
    )


def make_tick(town, *args, **kwargs):
    """A :class:`Tick` of ``make_state(*args, **kwargs)`` in ``town``."""
    return Tick(make_state(*args, **kwargs), town)


@pytest.fixture
def kit():
    """The scripted-world helpers."""
    return SimpleNamespace(
        FakeTown=FakeTown, make_route=make_route, make_state=make_state,
        make_tick=make_tick, make_actors=make_actors,
        AB=AB, BC=BC, CD=CD, BA=BA, DC=DC, CB=CB, W=W, EAST_Y=EAST_Y, WEST_Y=WEST_Y,
    )
