"""TownMap: the queryable, read-only map of one town (see docs/contracts.md).

Built once per town by :func:`harness.world.towns.get_town`; every query is
answered from precomputed tables and a uniform-grid index of lane bounding
boxes, never by a scan over all lanes.

Sign convention. highway-env's ``lane.local_coordinates`` returns a lateral
coordinate along ``direction_lateral = (-dir_y, dir_x)`` for straight lanes,
and ``direction * (radius - r)`` for arcs; both are +90 deg (CCW) from the lane
direction, i.e. to the LEFT in our right-handed frame (highway-env's screen
draws y downwards, which is why it looks like "right" there). So
:attr:`LaneQuery.lateral` is that value unchanged: positive to the left.
tests/harness/world/test_map.py checks it analytically on straight and arc lanes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from highway_env.road.lane import AbstractLane, CircularLane, StraightLane
from highway_env.road.road import RoadNetwork

from harness.world.geometry import point_in_polygon
from harness.world.layout import (
    Crosswalk,
    DenseRoute,
    Junction,
    LaneIndex,
    LaneQuery,
    MapLayers,
    StopLine,
    StopSign,
    TrafficLight,
)
from harness.world.spatial import BoxGrid

LANE_MARGIN = 5.0
"""Lane boxes are grown by this much (m) for the index: a point within this
distance of a lane always finds it in its own cell."""
SEARCH_RADIUS = 40.0
"""``lane_at`` returns None beyond this distance from every lane, m."""
HEADING_WEIGHT = 1.0
"""m per rad of heading mismatch when ``lane_at`` is given a heading (as highway-env)."""


@dataclass(frozen=True)
class SidewalkGraph:
    """Pedestrian graph over sidewalks and crosswalks.

    Attributes:
        nodes: (Q, 2) float positions on sidewalk centre lines, m.
        edges: (E, 2) int node pairs (i < j), undirected.
        edge_crosswalk: (E,) int crosswalk id of a crossing edge, -1 otherwise.
    """

    nodes: np.ndarray
    edges: np.ndarray
    edge_crosswalk: np.ndarray


def _lane_params(lane: AbstractLane) -> tuple:
    """Plain-float geometry for fast local coordinates."""
    if type(lane) is StraightLane:
        return (0, float(lane.start[0]), float(lane.start[1]), float(lane.direction[0]),
                float(lane.direction[1]), float(lane.length), float(lane.width),
                float(lane.heading))
    if type(lane) is CircularLane:
        return (1, float(lane.center[0]), float(lane.center[1]), float(lane.radius),
                float(lane.start_phase), float(lane.direction), float(lane.length),
                float(lane.width))
    return (2, lane)


def _local(p: tuple, x: float, y: float) -> tuple[float, float, float, float, float]:
    """(s, lateral-left, heading, width, length) of point (x, y) on a lane."""
    kind = p[0]
    if kind == 0:
        _, x0, y0, cx, cy, length, w, hd = p
        dx, dy = x - x0, y - y0
        return dx * cx + dy * cy, -dx * cy + dy * cx, hd, w, length
    if kind == 1:
        _, ccx, ccy, rad, phi0, dirn, length, w = p
        dx, dy = x - ccx, y - ccy
        phi = math.atan2(dy, dx)
        phi = phi0 + (phi - phi0 + math.pi) % (2 * math.pi) - math.pi
        s = dirn * (phi - phi0) * rad
        lat = dirn * (rad - math.hypot(dx, dy))
        return s, lat, phi0 + dirn * s / rad + dirn * math.pi / 2, w, length
    lane = p[1]
    s, lat = lane.local_coordinates(np.array([x, y]))
    return float(s), float(lat), float(lane.heading_at(s)), float(lane.width_at(s)), lane.length


def _lane_box(lane: AbstractLane, margin: float) -> tuple[float, float, float, float]:
    n = max(2, int(lane.length // 2) + 2)
    pts = np.array([lane.position(lane.length * i / (n - 1), 0.0) for i in range(n)])
    g = lane.width_at(0.0) / 2 + margin
    return (pts[:, 0].min() - g, pts[:, 1].min() - g, pts[:, 0].max() + g, pts[:, 1].max() + g)


class TownMap:
    """Read-only map of a town. Attributes are fixed after construction.

    Attributes:
        name: town name (``town01`` ...).
        network: the highway-env ``RoadNetwork`` (world internals only; do not mutate).
        layers: drawable geometry.
        junctions, traffic_lights, stop_signs, crosswalks: layout records (tuples).
        spawn_points: (S, 3) x, y, yaw on road lanes outside junctions, >= 10 m
            apart along each lane.
        parking_spots: (P, 3) x, y, yaw in the parking shoulders.
        sidewalk_graph: :class:`SidewalkGraph`.
        lane_indices: every lane index, in build order.
    """

    def __init__(self, name: str, network: RoadNetwork, *, layers: MapLayers,
                 junctions: tuple[Junction, ...], traffic_lights: tuple[TrafficLight, ...],
                 stop_signs: tuple[StopSign, ...], crosswalks: tuple[Crosswalk, ...],
                 successors: dict[LaneIndex, list[LaneIndex]],
                 speed_limits: dict[LaneIndex, float], lane_junction: dict[LaneIndex, int],
                 control: dict[LaneIndex, TrafficLight | StopSign], spawn_points: np.ndarray,
                 parking_spots: np.ndarray, sidewalk_graph: SidewalkGraph) -> None:
        s = object.__setattr__
        s(self, "name", name)
        s(self, "network", network)
        s(self, "layers", layers)
        s(self, "junctions", tuple(junctions))
        s(self, "traffic_lights", tuple(traffic_lights))
        s(self, "stop_signs", tuple(stop_signs))
        s(self, "crosswalks", tuple(crosswalks))
        for arr in (spawn_points, parking_spots, sidewalk_graph.nodes, sidewalk_graph.edges,
                    sidewalk_graph.edge_crosswalk):
            arr.setflags(write=False)
        s(self, "spawn_points", spawn_points)
        s(self, "parking_spots", parking_spots)
        s(self, "sidewalk_graph", sidewalk_graph)
        idx = tuple((f, t, i) for f, tos in network.graph.items() for t, ls in tos.items()
                    for i in range(len(ls)))
        s(self, "lane_indices", idx)
        s(self, "_lanes", {i: network.get_lane(i) for i in idx})
        s(self, "_succ", {i: tuple(successors.get(i, ())) for i in idx})
        pred: dict[LaneIndex, list[LaneIndex]] = {i: [] for i in idx}
        for i in idx:
            for j in successors.get(i, ()):
                pred[j].append(i)
        s(self, "_pred", {i: tuple(v) for i, v in pred.items()})
        s(self, "_speed", dict(speed_limits))
        s(self, "_lane_junction", dict(lane_junction))
        s(self, "_control", dict(control))
        s(self, "_params", [_lane_params(self._lanes[i]) for i in idx])
        s(self, "_lane_grid", BoxGrid(np.array([_lane_box(self._lanes[i], LANE_MARGIN)
                                                for i in idx]), cell=10.0))
        s(self, "_jpolys", [j.polygon.tolist() for j in junctions])
        s(self, "_junction_grid", BoxGrid(np.array(
            [[j.polygon[:, 0].min(), j.polygon[:, 1].min(), j.polygon[:, 0].max(),
              j.polygon[:, 1].max()] for j in junctions]).reshape(-1, 4), cell=20.0))

    def __setattr__(self, key, value):
        raise AttributeError(f"TownMap is read-only (tried to set {key!r})")

    def __repr__(self) -> str:
        return (f"TownMap({self.name!r}, lanes={len(self.lane_indices)}, "
                f"junctions={len(self.junctions)})")

    # -- lanes ------------------------------------------------------------------------
    def lane(self, lane_index: LaneIndex) -> AbstractLane:
        """The highway-env lane (``position(s, r)``, ``heading_at(s)``, ``length``)."""
        return self._lanes[tuple(lane_index)]

    def _best(self, cands, x: float, y: float, heading: float | None):
        best = None
        for k in cands:
            s, lat, hd, w, length = _local(self._params[k], x, y)
            dist = abs(lat) + max(s - length, 0.0) + max(-s, 0.0)
            score = dist
            if heading is not None:
                score += HEADING_WEIGHT * abs((heading - hd + math.pi) % (2 * math.pi) - math.pi)
            if best is None or score < best[0]:
                best = (score, dist, k, s, lat, hd, w, length)
        return best

    def lane_at(self, xy, heading: float | None = None) -> LaneQuery | None:
        """The closest lane to point ``xy`` (optionally weighting the heading
        mismatch), or None if no lane is within ``SEARCH_RADIUS`` m."""
        x, y = float(xy[0]), float(xy[1])
        grid = self._lane_grid
        best = self._best(grid.query_point(x, y), x, y, heading)
        if best is None or best[1] > LANE_MARGIN:
            r = SEARCH_RADIUS if best is None else best[1]
            best = self._best(grid.query_radius(x, y, r), x, y, heading)
            if best is None or best[1] > SEARCH_RADIUS:
                return None
        _, _, k, s, lat, hd, w, length = best
        on = abs(lat) <= w / 2 and 0.0 <= s <= length
        return LaneQuery(self.lane_indices[k], s, lat, (hd + math.pi) % (2 * math.pi) - math.pi,
                         w, on)

    def lanes_near(self, xy, radius: float) -> list[LaneIndex]:
        """Lanes whose centre line passes within ``radius`` m of ``xy``, nearest first."""
        x, y = float(xy[0]), float(xy[1])
        found = []
        for k in self._lane_grid.query_radius(x, y, radius):
            s, lat, _, _, length = _local(self._params[k], x, y)
            over = max(s - length, 0.0) + max(-s, 0.0)
            d = math.hypot(lat, over)
            if d <= radius:
                found.append((d, k))
        found.sort()
        return [self.lane_indices[k] for _, k in found]

    def successors(self, lane_index: LaneIndex) -> tuple[LaneIndex, ...]:
        """Lanes that continue ``lane_index`` (through junctions: one per movement)."""
        return self._succ[tuple(lane_index)]

    def predecessors(self, lane_index: LaneIndex) -> tuple[LaneIndex, ...]:
        """Lanes that lead into ``lane_index``."""
        return self._pred[tuple(lane_index)]

    def left_neighbour(self, lane_index: LaneIndex) -> LaneIndex | None:
        """Same-direction lane to the left (towards the centre line), or None.
        Junction lanes have none (no lane changes inside junctions)."""
        f, t, i = lane_index
        if i == 0 or self.junction_of_lane(lane_index) is not None:
            return None
        return (f, t, i - 1)

    def right_neighbour(self, lane_index: LaneIndex) -> LaneIndex | None:
        """Same-direction lane to the right (towards the curb), or None."""
        f, t, i = lane_index
        if self.junction_of_lane(lane_index) is not None or i + 1 >= len(self.network.graph[f][t]):
            return None
        return (f, t, i + 1)

    def speed_limit(self, lane_index: LaneIndex) -> float:
        """Speed limit of the lane's road, m/s (junction lanes: the lower of the two roads)."""
        return self._speed[tuple(lane_index)]

    def junction_of_lane(self, lane_index: LaneIndex) -> int | None:
        """Junction id if the lane is a connector (or ring lane) inside a junction."""
        return self._lane_junction.get(tuple(lane_index))

    # -- junctions and control ---------------------------------------------------------
    def in_junction(self, xy) -> int | None:
        """Id of the junction whose box contains ``xy``, else None."""
        x, y = float(xy[0]), float(xy[1])
        for k in self._junction_grid.query_point(x, y):
            if point_in_polygon((x, y), self._jpolys[k]):
                return self.junctions[k].id
        return None

    def control_for_lane(self, lane_index: LaneIndex) -> TrafficLight | StopSign | None:
        """The light or stop sign governing the end of an approach lane, else None."""
        return self._control.get(tuple(lane_index))

    def stop_line(self, lane_index: LaneIndex) -> StopLine | None:
        """The stop line across an approach lane, else None."""
        rec = self._control.get(tuple(lane_index))
        if rec is None:
            return None
        return next(sl for sl in rec.stop_lines if sl.lane_index == tuple(lane_index))

    def on_lane(self, xy) -> bool:
        """Whether ``xy`` lies on a lane's surface (within its width, inside its length)."""
        q = self.lane_at(xy)
        return q is not None and q.on_lane

    def is_drivable(self, xy) -> bool:
        """Whether ``xy`` is on a lane (within its width) or inside a junction box."""
        return self.on_lane(xy) or self.in_junction(xy) is not None

    # -- routes -------------------------------------------------------------------------
    def plan_route(self, keypoints) -> DenseRoute:
        """Dense 1 m route through ``keypoints`` ((K, 2) m); see :mod:`harness.world.planner`."""
        from harness.world.planner import plan_route

        return plan_route(self, keypoints)
