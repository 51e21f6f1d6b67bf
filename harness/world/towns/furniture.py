"""Junction records, traffic lights, stop signs, crosswalks and stop lines.

Signal phase groups: approaches whose directions are opposite (within 30
degrees) share a group; every other approach gets its own. Groups are
numbered so that group 0 is the most north-south one (a 4-way grid junction:
group 0 = N and S approaches, group 1 = E and W). Left turns are permissive:
they are green together with the opposite straight movement and must yield
to it (as at most CARLA junctions). Movements of different approaches in
one group never cross otherwise (tested in tests/harness/world/test_towns.py).

A crosswalk across arm k gets the group of the approach most perpendicular
to arm k (its pedestrians walk parallel to that traffic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.world.geometry import point_in_polygon
from harness.world.layout import (
    Crosswalk,
    Junction,
    JunctionControl,
    LaneIndex,
    StopLine,
    StopSign,
    TrafficLight,
)
from harness.world.towns.builder import Arm, NetworkBuilder

CROSSWALK_WIDTH = 3.0
"""Painted crosswalk depth along the road, m."""
STOP_LINE_GAP = 1.0
"""Gap between the stop line and the crosswalk (or junction mouth), m."""
LIGHT_HEIGHT = 5.0
SIGN_HEIGHT = 2.0


@dataclass
class Furniture:
    """Everything that :func:`place_furniture` builds (internal)."""

    junctions: tuple[Junction, ...]
    junction_ids: dict[str, int]
    traffic_lights: tuple[TrafficLight, ...]
    stop_signs: tuple[StopSign, ...]
    crosswalks: tuple[Crosswalk, ...]
    crosswalk_arms: dict[tuple[str, str], int]  # (junction, arm name) -> crosswalk id
    control: dict[LaneIndex, TrafficLight | StopSign]


def _neighbours(nb: NetworkBuilder, arm: Arm) -> tuple[Arm, Arm]:
    arms = nb.arms[arm.junction]
    k = arms.index(arm)
    return arms[k - 1], arms[(k + 1) % len(arms)]


def has_crosswalk(nb: NetworkBuilder, arm: Arm) -> bool:
    """Whether an arm gets a crosswalk: the junction allows them, it has 3+ arms,
    and the arm's road has sidewalks, or both neighbouring arms do (a ramp or a
    country road entering a town junction)."""
    if not nb.jspecs[arm.junction].crosswalks or len(nb.arms[arm.junction]) < 3:
        return False
    prev, nxt = _neighbours(nb, arm)
    return arm.road.sidewalk > 0 or (prev.road.sidewalk > 0 and nxt.road.sidewalk > 0)


def walk_width(nb: NetworkBuilder, arm: Arm) -> float:
    """Sidewalk width at the ends of an arm's crosswalk, m."""
    if arm.road.sidewalk > 0:
        return arm.road.sidewalk
    return max(a.road.sidewalk for a in _neighbours(nb, arm))


def _groups(arms: list[Arm]) -> dict[int, int]:
    """Arm position -> phase group for the arms that have in-lanes."""
    idx = [i for i, a in enumerate(arms) if a.n_in > 0]
    pairs: list[list[int]] = []
    free = list(idx)
    while free:
        i = free.pop(0)
        best, best_gap = None, math.radians(150)
        for j in free:
            gap = abs(((arms[j].yaw - arms[i].yaw + math.pi) % (2 * math.pi)) - math.pi)
            if gap > best_gap:
                best, best_gap = j, gap
        if best is not None:
            free.remove(best)
            pairs.append([i, best])
        else:
            pairs.append([i])
    pairs.sort(key=lambda g: (-max(abs(math.sin(arms[k].yaw)) for k in g), g[0]))
    return {k: gi for gi, g in enumerate(pairs) for k in g}


def _clear(nb: NetworkBuilder, pos: np.ndarray) -> bool:
    """Whether ``pos`` is off every road's carriageway (a pole may stand there)."""
    for arms in nb.arms.values():
        for a in arms:
            c = np.array(nb.jspecs[a.junction].xy, float)
            rel = pos - c
            along, lat = float(rel @ a.u), float(rel @ a.n)
            if 0.0 <= along <= a.d + 30.0 and -a.hw_right - 0.5 <= lat <= a.hw_left + 0.5:
                return False
    return True


def _stop_lines(nb: NetworkBuilder, arm: Arm) -> tuple[StopLine, ...]:
    gap = STOP_LINE_GAP + (CROSSWALK_WIDTH if has_crosswalk(nb, arm) else 0.0)
    out = []
    for idx in arm.in_lanes:
        lane = nb.net.get_lane(idx)
        s = float(lane.length - gap)
        w = lane.width_at(s) / 2
        p0, p1 = lane.position(s, w), lane.position(s, -w)
        out.append(StopLine(idx, (float(p0[0]), float(p0[1])), (float(p1[0]), float(p1[1])), s))
    return tuple(out)


def place_furniture(nb: NetworkBuilder) -> Furniture:
    """Build junction records, lights, signs, crosswalks and the lane->control map."""
    junctions, lights, signs, crosswalks = [], [], [], []
    jids: dict[str, int] = {}
    cw_arms: dict[tuple[str, str], int] = {}
    control: dict[LaneIndex, TrafficLight | StopSign] = {}
    for jid, (jname, js) in enumerate(nb.jspecs.items()):
        jids[jname] = jid
        arms = nb.arms[jname]
        c = np.array(js.xy, float)
        groups = _groups(arms) if js.control == JunctionControl.SIGNAL else {}
        n_groups = len(set(groups.values()))
        junctions.append(Junction(jid, (float(c[0]), float(c[1])), nb.junction_polygon(jname),
                                  js.control, n_groups))
        for k, a in enumerate(arms):
            if has_crosswalk(nb, a):
                lg = None
                if groups:
                    cands = [(abs(float(np.dot(arms[g].u, a.u))), g) for g in groups
                             if groups[g] != groups.get(k, -1)]
                    lg = groups[min(cands)[1]] if cands else None
                p = [c + a.u * a.d - a.n * a.hw_right, c + a.u * a.d + a.n * a.hw_left,
                     c + a.u * (a.d + CROSSWALK_WIDTH) + a.n * a.hw_left,
                     c + a.u * (a.d + CROSSWALK_WIDTH) - a.n * a.hw_right]
                cw_arms[(jname, a.name)] = len(crosswalks)
                crosswalks.append(Crosswalk(len(crosswalks), jid, np.array(p), lg))
            if a.n_in == 0:
                continue
            sl = _stop_lines(nb, a)
            if js.control == JunctionControl.SIGNAL:
                pos = c - a.u * (a.d + 1.0) + a.n * (a.hw_left + 1.5)  # far side, right
                if point_in_polygon(pos, junctions[-1].polygon) or not _clear(nb, pos):
                    gap = CROSSWALK_WIDTH if has_crosswalk(nb, a) else 0.0
                    pos = c + a.u * (a.d + gap + 2.0) + a.n * (a.hw_left + 1.5)  # near side
                rec = TrafficLight(len(lights), jid, (float(pos[0]), float(pos[1]), LIGHT_HEIGHT),
                                   a.yaw, sl, groups[k])
                lights.append(rec)
            elif js.control == JunctionControl.STOP or a.road.name in js.stop_arms:
                gap = CROSSWALK_WIDTH if has_crosswalk(nb, a) else 0.0
                pos = c + a.u * (a.d + gap + 1.5) + a.n * (a.hw_left + 0.8)
                rec = StopSign(len(signs), jid, (float(pos[0]), float(pos[1]), SIGN_HEIGHT),
                               a.yaw, sl)
                signs.append(rec)
            else:
                continue
            for line in sl:
                control[line.lane_index] = rec
    return Furniture(tuple(junctions), jids, tuple(lights), tuple(signs), tuple(crosswalks),
                     cw_arms, control)
