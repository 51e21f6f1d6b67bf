"""Pedestrians: 0.5 x 0.5 m boxes walking the town's sidewalk graph at about 1.4 m/s.

A pedestrian walks sidewalk edges, picking a random next edge at every node (never
straight back unless it is a dead end). Before a crosswalk edge it waits at the kerb
until crossing is allowed:

* signalised crosswalk (``Crosswalk.light_group`` set): that phase group is GREEN with
  enough green left to finish crossing, and no car is about to reach the crosswalk;
* stop or uncontrolled junction: no car is about to reach the crosswalk.

"About to reach": a car moving faster than 1 m/s whose distance to the crosswalk is less
than ``2 m + 2.5 s x speed``, or any car within 3 m of it (its body may be on it).
While a pedestrian crosses, the crosswalk is *occupied* and cars stop before it
(:mod:`harness.world.vehicles`).
Scripted pedestrians (scenarios) follow a given polyline and ignore the rules.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from harness.world.geometry import points_in_polygon
from harness.world.layout import LightState
from harness.world.signals import SignalController
from harness.world.spatial import PointGrid

CAR_TIME_GAP = 2.5
"""A car closer to a crosswalk than ``2 m + CAR_TIME_GAP x speed`` blocks crossing, s."""
CAR_BODY_CLEARANCE = 3.0
"""A car whose centre is closer than this to a crosswalk (its body may be on it) blocks
crossing, whatever its speed, m."""


def polygon_distance(points: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """(N,) distance of (N, 2) points to polygon ``poly`` (K, 2); 0 inside, m."""
    a, b = poly, np.roll(poly, -1, axis=0)
    ab = b - a
    ap = points[:, None, :] - a[None, :, :]
    f = np.clip((ap * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-12), 0.0, 1.0)
    d = np.linalg.norm(ap - f[..., None] * ab[None], axis=-1).min(axis=1)
    return np.where(points_in_polygon(points, poly), 0.0, d)


class WalkState(enum.Enum):
    """What a pedestrian is doing."""

    WALKING = "walking"
    WAITING = "waiting"  # at the kerb, before a crosswalk
    CROSSING = "crossing"
    DOWN = "down"  # hit by a vehicle: stays, removed later


class Pedestrian:
    """One pedestrian (a box of ``size`` x ``size`` m, ``height`` m tall).

    Attributes:
        id: actor id. x, y: centre, m. yaw: walking direction, rad. speed: m/s now.
        walk_speed: its walking speed, m/s. state: :class:`WalkState`.
        edge, forward, u: current sidewalk edge, direction on it, distance walked on it (m).
        path: (K, 2) polyline of a scripted pedestrian (None for graph walkers).
        scripted: True for scenario pedestrians (never despawned by traffic).
        down_t: time it was hit, s.
    """

    def __init__(self, pid: int, x: float, y: float, yaw: float, walk_speed: float,
                 size: float, height: float) -> None:
        self.id = pid
        self.x, self.y, self.yaw = float(x), float(y), float(yaw)
        self.walk_speed = float(walk_speed)
        self.speed = self.walk_speed
        self.length = self.width = float(size)
        self.height = float(height)
        self.state = WalkState.WALKING
        self.edge = -1
        self.forward = True
        self.u = 0.0
        self.prev_edge = -1
        self.path: np.ndarray | None = None
        self.path_u = 0.0
        self.scripted = False
        self.down_t: float | None = None

    @property
    def velocity(self) -> tuple[float, float]:
        """World velocity (vx, vy), m/s."""
        return self.speed * math.cos(self.yaw), self.speed * math.sin(self.yaw)

    def knock_down(self, t: float) -> None:
        """Hit by a vehicle: stop and lie there."""
        if self.state is not WalkState.DOWN:
            self.state, self.speed, self.down_t = WalkState.DOWN, 0.0, t


class PedestrianManager:
    """Moves pedestrians on a town's sidewalk graph.

    Args:
        town_map: the map (``sidewalk_graph``, ``crosswalks``).
        signals: the light controller (for signalised crosswalks).
        rng: the pedestrians' generator (routes, speeds).
    """

    def __init__(self, town_map, signals: SignalController, rng: np.random.Generator) -> None:
        g = town_map.sidewalk_graph
        self.nodes = np.asarray(g.nodes, dtype=float).reshape(-1, 2)
        self.edges = np.asarray(g.edges, dtype=np.int64).reshape(-1, 2)
        self.edge_cw = np.asarray(g.edge_crosswalk, dtype=np.int64).reshape(-1)
        a, b = self.nodes[self.edges[:, 0]], self.nodes[self.edges[:, 1]]
        self.edge_len = np.linalg.norm(b - a, axis=1)
        self.edge_mid = 0.5 * (a + b)
        adj: list[list[int]] = [[] for _ in range(len(self.nodes))]
        for e, (i, j) in enumerate(self.edges):
            adj[int(i)].append(e)
            adj[int(j)].append(e)
        self.adj = [tuple(v) for v in adj]
        self.crosswalks = {int(c.id): c for c in town_map.crosswalks}
        self._cw_center = {k: c.polygon.mean(axis=0) for k, c in self.crosswalks.items()}
        self._cw_radius = {k: float(np.max(np.linalg.norm(c.polygon - self._cw_center[k],
                                                          axis=1)))
                           for k, c in self.crosswalks.items()}
        self.signals = signals
        self.rng = rng
        self.pedestrians: list[Pedestrian] = []

    # ------------------------------------------------------------------ spawning
    def walkable_edges(self, cx: float, cy: float, r_min: float, r_max: float) -> np.ndarray:
        """Sidewalk (non-crosswalk) edges whose midpoint is in the ring, sorted ids."""
        d = np.hypot(self.edge_mid[:, 0] - cx, self.edge_mid[:, 1] - cy)
        return np.flatnonzero((d >= r_min) & (d <= r_max) & (self.edge_cw < 0))

    def spawn_on_edge(self, pid: int, e: int, speed: float, size: float,
                      height: float) -> Pedestrian:
        """A walker at a random point of sidewalk edge ``e``, in a random direction."""
        forward = bool(self.rng.integers(2))
        u = float(self.rng.uniform(0.0, self.edge_len[e]))
        p = Pedestrian(pid, 0.0, 0.0, 0.0, speed, size, height)
        p.edge, p.forward, p.u = int(e), forward, u
        self._place(p)
        self.pedestrians.append(p)
        return p

    def spawn_scripted(self, pid: int, path: np.ndarray, speed: float, size: float,
                       height: float) -> Pedestrian:
        """A scenario pedestrian walking polyline ``path`` ((K, 2), m) once, then standing."""
        path = np.asarray(path, dtype=float).reshape(-1, 2)
        d = path[1] - path[0] if len(path) > 1 else np.array([1.0, 0.0])
        p = Pedestrian(pid, path[0, 0], path[0, 1], math.atan2(d[1], d[0]), speed, size, height)
        p.path, p.scripted = path, True
        self.pedestrians.append(p)
        return p

    # ------------------------------------------------------------------ stepping
    def _ends(self, p: Pedestrian) -> tuple[int, int]:
        i, j = (int(v) for v in self.edges[p.edge])
        return (i, j) if p.forward else (j, i)

    def _place(self, p: Pedestrian) -> None:
        a, b = self._ends(p)
        pa, pb = self.nodes[a], self.nodes[b]
        L = max(self.edge_len[p.edge], 1e-6)
        f = min(max(p.u / L, 0.0), 1.0)
        p.x, p.y = float(pa[0] + f * (pb[0] - pa[0])), float(pa[1] + f * (pb[1] - pa[1]))
        p.yaw = math.atan2(pb[1] - pa[1], pb[0] - pa[0])

    def _choose_next(self, p: Pedestrian) -> None:
        """At the end node of the edge: pick the next edge (random, not back)."""
        _, node = self._ends(p)
        options = [e for e in self.adj[node] if e != p.edge] or [p.edge]
        e = options[int(self.rng.integers(len(options)))]
        p.prev_edge, p.edge = p.edge, int(e)
        p.forward = int(self.edges[e, 0]) == node
        p.u = 0.0
        p.state = WalkState.WAITING if self.edge_cw[e] >= 0 else WalkState.WALKING

    def crossing_allowed(self, cw_id: int, t: float, cars: PointGrid,
                         car_speed: np.ndarray, length: float, speed: float) -> bool:
        """Whether a pedestrian may step onto crosswalk ``cw_id`` now."""
        cw = self.crosswalks.get(cw_id)
        if cw is None:
            return True
        if cw.light_group is not None:
            jid, grp = cw.junction_id, cw.light_group
            if self.signals.group_state(jid, grp, t) is not LightState.GREEN:
                return False
            if self.signals.time_left(jid, grp, t) < length / max(speed, 0.1) + 1.0:
                return False
        c, r = self._cw_center[cw_id], self._cw_radius[cw_id]
        near = cars.query_radius(float(c[0]), float(c[1]), r + 40.0)
        if len(near) == 0:
            return True
        d = polygon_distance(cars.points[near], cw.polygon)
        v = car_speed[near]
        return not bool(np.any((d < CAR_BODY_CLEARANCE)
                               | ((v > 1.0) & (d < 2.0 + CAR_TIME_GAP * v))))

    def step(self, t: float, dt: float, cars: PointGrid, car_speed: np.ndarray) -> None:
        """Advance every pedestrian by ``dt``; ``cars`` indexes vehicle centres (with the
        ego) and ``car_speed`` (N,) their speeds, m/s."""
        for p in self.pedestrians:
            if p.state is WalkState.DOWN:
                continue
            if p.path is not None:
                self._step_scripted(p, dt)
                continue
            if p.state is WalkState.WAITING:
                e = p.edge
                if self.crossing_allowed(int(self.edge_cw[e]), t, cars, car_speed,
                                         float(self.edge_len[e]), p.walk_speed):
                    p.state = WalkState.CROSSING
                else:
                    p.speed = 0.0
                    continue
            p.speed = p.walk_speed
            p.u += p.walk_speed * dt
            while p.u >= self.edge_len[p.edge]:
                over = p.u - float(self.edge_len[p.edge])
                self._choose_next(p)
                if p.state is WalkState.WAITING:
                    break
                p.u = over
            self._place(p)

    def _step_scripted(self, p: Pedestrian, dt: float) -> None:
        path = p.path
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        total = float(seg.sum())
        p.path_u = min(p.path_u + p.walk_speed * dt, total)
        p.speed = p.walk_speed if p.path_u < total else 0.0
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        k = int(min(np.searchsorted(cum, p.path_u, side="right") - 1, len(seg) - 1))
        if k < 0:
            return
        f = (p.path_u - cum[k]) / max(seg[k], 1e-9)
        q = path[k] + f * (path[k + 1] - path[k])
        p.x, p.y = float(q[0]), float(q[1])
        p.yaw = math.atan2(path[k + 1, 1] - path[k, 1], path[k + 1, 0] - path[k, 0])

    def occupied_crosswalks(self) -> frozenset[int]:
        """Crosswalk ids a pedestrian is crossing now."""
        return frozenset(int(self.edge_cw[p.edge]) for p in self.pedestrians
                         if p.state is WalkState.CROSSING and p.edge >= 0
                         and self.edge_cw[p.edge] >= 0)

    def remove(self, ids: set[int]) -> None:
        """Drop the pedestrians with these ids."""
        self.pedestrians = [p for p in self.pedestrians if p.id not in ids]
