"""The pedestrian graph: sidewalk centre lines, junction corners, crossings.

Nodes: one per junction corner (between consecutive arms, where a sidewalk
meets it), points every ~20 m along each sidewalk, and two per crosswalk (its
ends, on the sidewalks). Edges: along the sidewalks, corner <-> crosswalk end,
and the crossing itself (``edge_crosswalk`` = crosswalk id, -1 elsewhere).
"""

from __future__ import annotations

import math

import numpy as np

from harness.world.towns.builder import NetworkBuilder
from harness.world.towns.furniture import CROSSWALK_WIDTH, Furniture, walk_width
from harness.world.towns.paths import offset_path, sample_path

NODE_SPACING = 20.0
"""Target spacing of sidewalk nodes along a road, m."""


class _Graph:
    def __init__(self) -> None:
        self.nodes: list[tuple[float, float]] = []
        self.edges: list[tuple[int, int]] = []
        self.cw: list[int] = []
        self.keyed: dict[tuple, int] = {}

    def node(self, xy, key=None) -> int:
        if key is not None and key in self.keyed:
            return self.keyed[key]
        self.nodes.append((float(xy[0]), float(xy[1])))
        if key is not None:
            self.keyed[key] = len(self.nodes) - 1
        return len(self.nodes) - 1

    def edge(self, i: int, j: int, cw: int = -1) -> None:
        if i != j:
            self.edges.append((min(i, j), max(i, j)))
            self.cw.append(cw)


def _corner_xy(nb: NetworkBuilder, jname: str, k: int) -> np.ndarray:
    """Sidewalk-centre corner point between arm k and arm k+1."""
    if nb.jspecs[jname].ring_radius > 0:
        from harness.world.towns.roundabout import ring_corner_xy

        return ring_corner_xy(nb, jname, k)
    arms = nb.arms[jname]
    a, b = arms[k], arms[(k + 1) % len(arms)]
    c = np.array(nb.jspecs[jname].xy, float)
    sa = a.road.sidewalk if a.road.sidewalk > 0 else b.road.sidewalk
    sb = b.road.sidewalk if b.road.sidewalk > 0 else a.road.sidewalk
    ma, mb = a.hw_left + sa / 2, b.hw_right + sb / 2
    hit = nb.curb_corner(jname, k, ma, mb)
    if hit is not None and hit[1] <= a.d + sa and hit[2] <= b.d + sb:
        return hit[0]
    if (b.yaw - a.yaw) % (2 * math.pi) >= math.radians(170):
        return c + 0.5 * (a.n * ma - b.n * mb)
    return c + 0.5 * (a.u * a.d + a.n * ma + b.u * b.d - b.n * mb)


def build_sidewalk_graph(nb: NetworkBuilder, furn: Furniture):
    """(nodes (Q, 2), edges (E, 2) int, edge_crosswalk (E,) int)."""
    g = _Graph()
    def corner(jname: str, k: int) -> int:
        k %= len(nb.arms[jname])
        return g.node(_corner_xy(nb, jname, k), ("corner", jname, k))

    for r in nb.roads:
        if r.sidewalk <= 0:
            continue
        arm_a, arm_b = nb.road_arms[r.name]
        ka = nb.arms[r.a].index(arm_a)
        kb = nb.arms[r.b].index(arm_b)
        path = nb.road_paths[r.name]
        for sgn in (+1, -1):
            off = sgn * (r.half_width(sgn) + r.sidewalk / 2)
            pts = sample_path(offset_path(path, off), 1.0)
            n_mid = max(0, int(math.floor(len(pts) / NODE_SPACING)) - 1)
            picks = [pts[int(round((i + 1) * (len(pts) - 1) / (n_mid + 1)))] for i in range(n_mid)]
            # right side (+1) of a->b: arm_a's right corner, arm_b's left corner
            start = corner(r.a, ka - 1) if sgn > 0 else corner(r.a, ka)
            end = corner(r.b, kb) if sgn > 0 else corner(r.b, kb - 1)
            prev = start
            for p in picks:
                cur = g.node(p)
                g.edge(prev, cur)
                prev = cur
            g.edge(prev, end)
    for (jname, arm_name), cw_id in furn.crosswalk_arms.items():
        arms = nb.arms[jname]
        k = next(i for i, a in enumerate(arms) if a.name == arm_name)
        a = arms[k]
        c = np.array(nb.jspecs[jname].xy, float)
        mid = c + a.u * (a.d + CROSSWALK_WIDTH / 2)
        sw = walk_width(nb, a)
        left = g.node(mid + a.n * (a.hw_left + sw / 2))
        right = g.node(mid - a.n * (a.hw_right + sw / 2))
        g.edge(left, corner(jname, k))
        g.edge(right, corner(jname, k - 1))
        g.edge(left, right, cw_id)
    nodes = np.array(g.nodes, dtype=float).reshape(-1, 2)
    edges = np.array(g.edges, dtype=np.int64).reshape(-1, 2)
    return nodes, edges, np.array(g.cw, dtype=np.int64)
