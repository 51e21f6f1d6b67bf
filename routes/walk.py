"""Drivable routes from a town's lane graph: random walks, their keypoints and statistics.

A walk starts at a spawn point and follows lane successors (never a lane twice, no
U-turn connectors) until a stop rule holds. Its keypoints sit on road lanes (never inside
a junction box), on every road lane longer than ``4 * END_MARGIN_M`` and at most
``KEYPOINT_SPACING_M`` metres apart along a lane, so that the town's planner
(``TownMap.plan_route``, shortest path between consecutive keypoints) rebuilds exactly the
walked lanes; :func:`realise` checks that it does.

Used by :mod:`routes.generate` only (it needs the real towns).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.world.geometry import points_in_polygon, wrap_angle
from harness.world.layout import DenseRoute, LaneIndex, RoadOption, StopSign, TrafficLight
from harness.world.map import TownMap

KEYPOINT_SPACING_M = 60.0
"""Largest gap between consecutive keypoints on one lane, m."""
END_MARGIN_M = 8.0
"""Start and end points keep this far from the ends of their lanes, m."""
UTURN_DEG = 135.0
"""A connector turning more than this is a U-turn, never walked."""
LENGTH_TOLERANCE_M = 3.0
"""The planned route may differ from the walk by this much (1 m resampling), m."""


@dataclass(frozen=True)
class Walk:
    """A path through the lane graph.

    Attributes:
        lanes: the lanes in driving order.
        s0: start position on the first lane, m.
        s1: end position on the last lane, m.
    """

    lanes: tuple[LaneIndex, ...]
    s0: float
    s1: float

    def length(self, town: TownMap) -> float:
        """Arc length from start to end, m."""
        if len(self.lanes) == 1:
            return self.s1 - self.s0
        inner = sum(town.lane(l).length for l in self.lanes[1:-1])
        return town.lane(self.lanes[0]).length - self.s0 + inner + self.s1


@dataclass(frozen=True)
class Crossing:
    """One junction the route passes.

    Attributes:
        junction_id: the junction. s_in, s_out: arc length entering / leaving it, m.
        command: RoadOption of the movement (LEFT, RIGHT, STRAIGHT, LANEFOLLOW).
        control: ``"signal"``, ``"stop"`` or ``"none"``: what governs the approach lane.
    """

    junction_id: int
    s_in: float
    s_out: float
    command: int
    control: str


@dataclass(frozen=True)
class Route:
    """A realised walk: keypoints, the planner's dense route and what it passes."""

    walk: Walk
    keypoints: tuple[tuple[float, float], ...]
    dense: DenseRoute
    crossings: tuple[Crossing, ...]

    @property
    def length_m(self) -> float:
        """Dense route length, m."""
        return float(self.dense.length_m)

    @property
    def intersections(self) -> int:
        """Distinct junctions passed."""
        return len({c.junction_id for c in self.crossings})


def _turn_deg(town: TownMap, lane: LaneIndex) -> float:
    ln = town.lane(lane)
    return abs(math.degrees(wrap_angle(ln.heading_at(ln.length) - ln.heading_at(0.0))))


StopRule = Callable[[float, int, float], bool]
"""``stop(length_m, junctions_passed, metres_since_last_junction) -> bool``."""


def random_walk(town: TownMap, rng: np.random.Generator, stop: StopRule,
                max_lanes: int = 400) -> Walk | None:
    """Walk from a random spawn point until ``stop`` holds at a point of a road lane.

    Returns None on a dead end (every successor already walked or a U-turn).
    """
    x, y, yaw = town.spawn_points[int(rng.integers(len(town.spawn_points)))]
    q = town.lane_at((x, y), yaw)
    if q is None or town.junction_of_lane(q.lane_index) is not None:
        return None
    first = town.lane(q.lane_index).length
    if not END_MARGIN_M <= q.s <= first - END_MARGIN_M:
        return None
    lanes, seen = [q.lane_index], {q.lane_index}
    length, junctions, exit_at = first - q.s, 0, 0.0
    while len(lanes) < max_lanes:
        last = lanes[-1]
        lane_len = town.lane(last).length
        in_junction = town.junction_of_lane(last) is not None
        if in_junction:
            exit_at = length
        elif stop(length - END_MARGIN_M, junctions, length - END_MARGIN_M - exit_at):
            before = length - lane_len  # route length at the start of this lane
            lo = (q.s if len(lanes) == 1 else 0.0) + END_MARGIN_M
            hi = lane_len - END_MARGIN_M
            s1 = next((float(v) for v in np.arange(lo, hi, 1.0)
                       if stop(before + v, junctions, before + v - exit_at)), hi)
            return Walk(tuple(lanes), float(q.s), s1)
        options = [n for n in town.successors(last)
                   if n not in seen and _turn_deg(town, n) <= UTURN_DEG]
        if not options:
            return None
        nxt = options[int(rng.integers(len(options)))]
        if town.junction_of_lane(nxt) is not None and not in_junction:
            junctions += 1
        lanes.append(nxt)
        seen.add(nxt)
        length += town.lane(nxt).length
    return None


def _spread(s_from: float, s_to: float) -> list[float]:
    """Points strictly inside (s_from, s_to) at most KEYPOINT_SPACING_M apart."""
    span = s_to - s_from
    n = max(1, math.ceil(span / KEYPOINT_SPACING_M))
    return [s_from + span * (k + 0.5) / n for k in range(n)]


def keypoints(town: TownMap, walk: Walk) -> tuple[tuple[float, float], ...]:
    """Keypoints on the walk's road lanes: the start, lane middles (or more on long lanes),
    the end; rounded to cm."""
    anchors: list[tuple[LaneIndex, float]] = [(walk.lanes[0], walk.s0)]
    last = len(walk.lanes) - 1
    for i, lane in enumerate(walk.lanes):
        if town.junction_of_lane(lane) is not None:
            continue
        lo = walk.s0 if i == 0 else END_MARGIN_M
        hi = walk.s1 if i == last else town.lane(lane).length - END_MARGIN_M
        if hi - lo > 2 * END_MARGIN_M:
            anchors += [(lane, s) for s in _spread(lo, hi)]
    anchors.append((walk.lanes[-1], walk.s1))
    points = []
    for lane, s in anchors:
        x, y = town.lane(lane).position(s, 0.0)
        p = (round(float(x), 2), round(float(y), 2))
        if not points or p != points[-1]:
            points.append(p)
    return tuple(points)


def _control(town: TownMap, approach: LaneIndex) -> str:
    rec = town.control_for_lane(approach)
    if isinstance(rec, TrafficLight):
        return "signal"
    if isinstance(rec, StopSign):
        return "stop"
    return "none"


def crossings(town: TownMap, dense: DenseRoute) -> tuple[Crossing, ...]:
    """The junctions ``dense`` passes, in order, with their movement and control."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense.points, axis=0),
                                                        axis=1))])
    out, i, n = [], 0, len(dense.lane_indices)
    while i < n:
        jid = town.junction_of_lane(dense.lane_indices[i])
        if jid is None:
            i += 1
            continue
        j = i
        while j + 1 < n and town.junction_of_lane(dense.lane_indices[j + 1]) == jid:
            j += 1
        approach = dense.lane_indices[i - 1] if i > 0 else dense.lane_indices[i]
        cmd = int(dense.commands[(i + j) // 2])
        out.append(Crossing(int(jid), float(s[i]), float(s[j]), cmd, _control(town, approach)))
        i = j + 1
    return tuple(out)


def realise(town: TownMap, walk: Walk) -> Route | None:
    """Plan the walk's keypoints; None unless the plan drives exactly the walked lanes."""
    kps = keypoints(town, walk)
    dense = town.plan_route(np.asarray(kps))
    walked = []
    for lane in dense.lane_indices:
        if not walked or walked[-1] != lane:
            walked.append(lane)
    if tuple(walked) != walk.lanes:
        return None
    if abs(float(dense.length_m) - walk.length(town)) > LENGTH_TOLERANCE_M:
        return None
    return Route(walk, kps, dense, crossings(town, dense))


def passes_crosswalk(town: TownMap, route: Route) -> bool:
    """Whether the dense route runs over a pedestrian crossing."""
    pts = route.dense.points
    lo, hi = pts.min(axis=0) - 10.0, pts.max(axis=0) + 10.0
    for cw in town.crosswalks:
        poly = np.asarray(cw.polygon)
        if (poly.min(axis=0) > hi).any() or (poly.max(axis=0) < lo).any():
            continue
        if points_in_polygon(pts, poly).any():
            return True
    return False


TURNS = (int(RoadOption.LEFT), int(RoadOption.RIGHT))
"""Junction movements that are turns."""
