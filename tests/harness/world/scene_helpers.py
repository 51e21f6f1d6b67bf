"""Shared set-ups for the dynamic-world tests (loaded by path: pytest importlib mode).

An "empty world" has no background traffic, pedestrians or parked cars; the ego is
parked on a curb spot far from the junction under test so it never interferes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from harness.world.config import EMPTY, WorldConfig
from harness.world.layout import JunctionControl
from harness.world.towns import TOWN_NAMES, get_town
from harness.world.world import World
from routes.spec import RouteSpec


def short_route(town: str, k: int = 0, length_m: float = 60.0, **kw) -> RouteSpec:
    """A route from spawn point ``k`` ``length_m`` m along the lane graph."""
    m = get_town(town)
    x, y, yaw = (float(v) for v in m.spawn_points[k])
    q = m.lane_at((x, y), yaw)
    li, s, left = q.lane_index, q.s, length_m
    while True:
        lane = m.lane(li)
        if lane.length - s >= left or not m.successors(li):
            end = lane.position(min(lane.length, s + left), 0.0)
            break
        left -= lane.length - s
        li, s = m.successors(li)[-1], 0.0
    return RouteSpec("t", town, ((x, y), (float(end[0]), float(end[1]))), **kw)


def _arms(m, jid: int) -> list:
    """Approach lanes of junction ``jid``: non-junction lanes leading into its connectors."""
    found = []
    for li in m.lane_indices:
        if m.junction_of_lane(li) is not None:
            continue
        if any(m.junction_of_lane(c) == jid for c in m.successors(li)):
            found.append(li)
    return sorted(found)


def find_junction(kind: str, n_arms: int = 4, min_approach: float = 90.0):
    """(town, junction id) of the first junction of control ``kind`` with ``n_arms``
    approach roads all at least ``min_approach`` m long."""
    want = JunctionControl(kind)
    for town in TOWN_NAMES:
        m = get_town(town)
        for j in m.junctions:
            if j.control is not want:
                continue
            lanes = _arms(m, j.id)
            roads = {li[:2] for li in lanes}
            if len(roads) == n_arms and all(m.lane(li).length >= min_approach for li in lanes):
                return town, j.id
    raise LookupError(f"no {kind} junction with {n_arms} arms in {TOWN_NAMES}")


def empty_world(town: str, far_from: tuple[float, float], config: WorldConfig = EMPTY,
                seed: int = 0) -> World:
    """A world with no other actors; the ego parked at the curb spot farthest from
    ``far_from`` (its route starts there too, so it claims no junction near the test)."""
    m = get_town(town)
    sp = np.asarray(m.spawn_points)
    k = int(np.argmax(np.hypot(sp[:, 0] - far_from[0], sp[:, 1] - far_from[1])))
    world = World(config)
    world.reset(short_route(town, k, traffic_density=0.0, pedestrian_density=0.0), seed)
    pk = np.asarray(m.parking_spots)
    if len(pk):
        j = int(np.argmax(np.hypot(pk[:, 0] - far_from[0], pk[:, 1] - far_from[1])))
        world.ego.x, world.ego.y, world.ego.yaw = (float(v) for v in pk[j])
    return world


def approach_lanes(world: World, jid: int) -> list:
    """One approach lane per arm (the one nearest the centre line), sorted."""
    by_road: dict = {}
    for li in _arms(world.map, jid):
        by_road.setdefault(li[:2], li)
    return [by_road[r] for r in sorted(by_road)]


def straight_connector(world: World, li):
    """The successor connector of ``li`` with the least heading change."""
    g = world.graph
    h0 = float(g.info(li).lane.heading_at(g.info(li).length))

    def turn(c):
        lane = g.info(c).lane
        return abs(math.remainder(float(lane.heading_at(lane.length)) - h0, 2 * math.pi))

    return min(g.info(li).successors, key=turn)


def quiet(config: WorldConfig = EMPTY, **kw) -> WorldConfig:
    """``config`` with some fields replaced."""
    return replace(config, **kw)
