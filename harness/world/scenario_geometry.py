"""Route and junction geometry for the scenario events (:mod:`harness.world.scenarios`).

Pure look-ups on the dense route and the town map: arc lengths along the route,
the lane under a route point, the junction a route crosses next, the connectors
whose paths cross the route inside it (with the conflict point), and whether a
stretch of lane is free of vehicles. Frame: world, yaw CCW, lateral left > 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.world.layout import DenseRoute, LaneIndex


class RouteFrame:
    """Arc-length access to a dense route.

    Attributes:
        route: the DenseRoute. s: (M,) cumulative arc length, m.
    """

    def __init__(self, route: DenseRoute) -> None:
        self.route = route
        seg = np.hypot(*np.diff(route.points, axis=0).T)
        self.s = np.concatenate([[0.0], np.cumsum(seg)])

    @property
    def length(self) -> float:
        """Total arc length, m."""
        return float(self.s[-1])

    def index_at(self, s: float) -> int:
        """Index of the route point at or just before arc length ``s``."""
        return int(np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 1))

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """World ``(x, y, yaw)`` of the route at arc length ``s`` (clamped to the route)."""
        i = self.index_at(s)
        j = min(i + 1, len(self.s) - 1)
        u = 0.0 if j == i else float(np.clip((s - self.s[i]) / (self.s[j] - self.s[i]), 0, 1))
        p = (1 - u) * self.route.points[i] + u * self.route.points[j]
        return float(p[0]), float(p[1]), float(self.route.yaw[i])

    def point_beside(self, s: float, lateral: float) -> tuple[float, float]:
        """The point ``lateral`` m to the left (> 0) of the route at ``s``."""
        x, y, yaw = self.pose_at(s)
        return x - lateral * math.sin(yaw), y + lateral * math.cos(yaw)

    def lane_at(self, s: float) -> LaneIndex:
        """The route's lane at arc length ``s``."""
        return tuple(self.route.lane_indices[self.index_at(s)])

    def lanes_from(self, s: float, graph) -> list[LaneIndex]:
        """The route's lanes from ``s`` on, while each is a successor of the one before
        (a lane change ends the list): a car ``route`` that follows the ego's."""
        out: list[LaneIndex] = []
        for li in self.route.lane_indices[self.index_at(s):]:
            li = tuple(li)
            if out and li == out[-1]:
                continue
            if out and li not in graph.info(out[-1]).successors:
                break
            out.append(li)
        return out


def lane_s(town_map, lane_index: LaneIndex, xy) -> float:
    """Longitudinal coordinate of ``xy`` on ``lane_index``, m."""
    s, _ = town_map.lane(lane_index).local_coordinates(np.asarray(xy, dtype=float))
    return float(s)


def lane_polyline(town_map, lane_index: LaneIndex, step: float = 1.0) -> np.ndarray:
    """(K, 2) centre-line points of a lane every ``step`` m (both ends included)."""
    lane = town_map.lane(lane_index)
    length = float(lane.length)
    s = np.append(np.arange(0.0, length, step), length)
    return np.array([lane.position(float(si), 0.0) for si in s])


@dataclass(frozen=True)
class JunctionSpan:
    """Where the route crosses a junction.

    Attributes:
        junction_id: the junction.
        entry_s, exit_s: route arc lengths where the route enters and leaves it, m.
        approach: the route's lane before the junction; connector: its lane inside.
    """

    junction_id: int
    entry_s: float
    exit_s: float
    approach: LaneIndex
    connector: LaneIndex


def next_junction(frame: RouteFrame, graph, s_from: float, max_ahead: float = 120.0
                  ) -> JunctionSpan | None:
    """The first junction the route enters after ``s_from`` (within ``max_ahead`` m)."""
    lanes = frame.route.lane_indices
    i0 = frame.index_at(s_from)
    i_end = frame.index_at(s_from + max_ahead)
    for i in range(i0, i_end + 1):
        j = graph.junction_of(tuple(lanes[i]))
        if j is None:
            continue
        k = i
        while k + 1 < len(lanes) and graph.junction_of(tuple(lanes[k + 1])) == j:
            k += 1
        approach = tuple(lanes[i - 1]) if i > 0 else tuple(lanes[i])
        return JunctionSpan(int(j), float(frame.s[i]), float(frame.s[min(k + 1, len(lanes) - 1)]),
                            approach, tuple(lanes[i]))
    return None


def first_crossing(a: np.ndarray, b: np.ndarray) -> tuple[float, float] | None:
    """First intersection of polylines ``a`` (N, 2) and ``b`` (K, 2), as arc lengths
    ``(s_a, s_b)`` along each, or None. Vectorised segment-segment test."""
    p, r = a[:-1], np.diff(a, axis=0)  # (N-1, 2)
    q, d = b[:-1], np.diff(b, axis=0)  # (K-1, 2)
    den = r[:, None, 0] * d[None, :, 1] - r[:, None, 1] * d[None, :, 0]  # (N-1, K-1)
    qp = q[None] - p[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qp[..., 0] * d[None, :, 1] - qp[..., 1] * d[None, :, 0]) / den
        u = (qp[..., 0] * r[:, None, 1] - qp[..., 1] * r[:, None, 0]) / den
    hit = (np.abs(den) > 1e-12) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    if not hit.any():
        return None
    ia, ib = np.argwhere(hit)[0]
    la = np.concatenate([[0.0], np.cumsum(np.hypot(*r.T))])
    lb = np.concatenate([[0.0], np.cumsum(np.hypot(*d.T))])
    return (float(la[ia] + t[ia, ib] * np.hypot(*r[ia])),
            float(lb[ib] + u[ia, ib] * np.hypot(*d[ib])))


@dataclass(frozen=True)
class Crossing:
    """A connector whose path crosses the route inside a junction.

    Attributes:
        connector: the crossing connector; approach: a lane leading into it.
        s_on_connector: arc length of the conflict point along the connector, m.
        s_on_route: arc length of the conflict point along the route, m.
        angle: the crossing angle, rad in [0, pi].
        side: +1 if it comes from the ego's left, -1 from the right.
    """

    connector: LaneIndex
    approach: LaneIndex
    s_on_connector: float
    s_on_route: float
    angle: float
    side: int


def crossings(town_map, graph, frame: RouteFrame, span: JunctionSpan,
              min_angle: float = math.radians(45.0)) -> list[Crossing]:
    """Connectors of ``span``'s junction that cross the route at ``min_angle`` or more,
    from approaches other than the ego's, nearest conflict first."""
    i0, i1 = frame.index_at(span.entry_s - 2.0), frame.index_at(span.exit_s + 2.0)
    ego_pts = frame.route.points[i0:i1 + 1]
    out = []
    for conn in graph.connectors(span.junction_id):
        preds = graph.info(conn).predecessors
        if conn == span.connector or not preds or span.approach in preds:
            continue
        pts = lane_polyline(town_map, conn)
        hit = first_crossing(ego_pts, pts)
        if hit is None:
            continue
        s_route = float(frame.s[i0]) + hit[0]
        i = frame.index_at(s_route)
        ego_yaw = float(frame.route.yaw[i])
        lane = town_map.lane(conn)
        other_yaw = float(lane.heading_at(hit[1]))
        rel = (other_yaw - ego_yaw + math.pi) % (2 * math.pi) - math.pi
        angle = abs(rel)
        if angle < min_angle or angle > math.pi - min_angle * 0.5:
            continue
        # Coming from the left means heading to the ego's right (rel < 0).
        out.append(Crossing(conn, preds[0], hit[1], s_route, angle, 1 if rel < 0 else -1))
    return sorted(out, key=lambda c: (c.s_on_route, c.connector))


def vehicles_on(world, lane_index: LaneIndex, s0: float, s1: float) -> int:
    """How many cars have their centre on ``lane_index`` between ``s0`` and ``s1`` m."""
    n = 0
    for v in world.traffic.vehicles:
        if tuple(v.lane_index) == tuple(lane_index) and s0 <= v.s <= s1:
            n += 1
    return n


def upstream(graph, lane_index: LaneIndex, distance: float) -> tuple[list[LaneIndex], float]:
    """Walk ``distance`` m upstream from the *end* of ``lane_index`` through first
    predecessors. Returns the lanes (most upstream first, ending with ``lane_index``)
    and the start coordinate ``s`` on the first one (0 if the walk ran out of road)."""
    lanes = [tuple(lane_index)]
    remaining = distance
    while True:
        length = graph.info(lanes[0]).length
        if remaining <= length:
            return lanes, length - remaining
        preds = graph.info(lanes[0]).predecessors
        if not preds or graph.junction_of(preds[0]) is not None:
            return lanes, 0.0
        remaining -= length
        lanes.insert(0, tuple(preds[0]))


def cars_on_lanes(world, lanes: list[LaneIndex], s0: float) -> int:
    """Cars on ``lanes[0]`` beyond ``s0`` m or anywhere on ``lanes[1:]``."""
    n = vehicles_on(world, lanes[0], s0, math.inf)
    for li in lanes[1:]:
        n += vehicles_on(world, li, -math.inf, math.inf)
    return n


def cars_along(world, frame: RouteFrame, s0: float, s1: float, half_width: float = 2.5
               ) -> int:
    """Cars whose centre is within ``half_width`` m of the route between ``s0`` and ``s1``."""
    i0, i1 = frame.index_at(s0), frame.index_at(s1)
    pts = frame.route.points[i0:i1 + 1]
    if not len(pts) or not world.traffic.vehicles:
        return 0
    xy = np.array([v.position for v in world.traffic.vehicles]).reshape(-1, 2)
    d = np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1])
    return int((d.min(axis=1) < half_width).sum())


def first_car_ahead(world, frame: RouteFrame, s0: float, s1: float, half_width: float = 1.5):
    """The nearest car driving along the route with its centre within ``half_width`` m
    of it between arc lengths ``s0`` and ``s1``: ``(vehicle, s)``, or None."""
    i0, i1 = frame.index_at(s0), frame.index_at(s1)
    pts, yaw = frame.route.points[i0:i1 + 1], frame.route.yaw[i0:i1 + 1]
    cars = world.traffic.vehicles
    if not len(pts) or not cars:
        return None
    xy = np.array([v.position for v in cars]).reshape(-1, 2)
    d = np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1])  # (N, K)
    k = d.argmin(axis=1)
    heading = np.array([v.heading for v in cars])
    ok = (d[np.arange(len(cars)), k] < half_width) & (np.cos(heading - yaw[k]) > 0.7)
    if not ok.any():
        return None
    j = int(np.flatnonzero(ok)[np.argmin(k[ok])])
    return cars[j], float(frame.s[i0 + k[j]])


def oncoming_cars(world, frame: RouteFrame, s0: float, s1: float, lat_min: float,
                  lat_max: float) -> list:
    """Cars driving against the route on its left (``lat_min <= lateral <= lat_max``
    m) whose centre projects between arc lengths ``s0`` and ``s1``."""
    i0, i1 = frame.index_at(s0), frame.index_at(s1)
    pts, yaw = frame.route.points[i0:i1 + 1], frame.route.yaw[i0:i1 + 1]
    cars = world.traffic.vehicles
    if len(pts) < 2 or not cars:
        return []
    xy = np.array([v.position for v in cars]).reshape(-1, 2)
    d = np.hypot(xy[:, None, 0] - pts[None, :, 0], xy[:, None, 1] - pts[None, :, 1])
    k = d.argmin(axis=1)
    dx, dy = xy[:, 0] - pts[k, 0], xy[:, 1] - pts[k, 1]
    lat = -dx * np.sin(yaw[k]) + dy * np.cos(yaw[k])
    heading = np.array([v.heading for v in cars])
    inside = (k > 0) & (k < len(pts) - 1)
    ok = inside & (lat >= lat_min) & (lat <= lat_max) & (np.cos(heading - yaw[k]) < -0.7)
    return [cars[j] for j in np.flatnonzero(ok)]
