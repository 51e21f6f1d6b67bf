"""Grid-like recipes: lattices of streets, with degree-2 nodes contracted.

A lattice node where exactly two roads meet is not a junction: the two roads
are merged into one (a bend with a ``via`` point, or a straight road if they
are collinear). So the corners of a rectangular grid become rounded bends and
dropping interior edges gives T-junctions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from harness.world.layout import JunctionControl
from harness.world.towns.specs import JunctionSpec, RoadSpec


def jname(i: int, j: int) -> str:
    """Readable junction name of grid node (column i, row j)."""
    return f"J{i}{j}"


def reverse_road(r: RoadSpec) -> RoadSpec:
    """The same road described from ``b`` to ``a``."""
    return replace(r, a=r.b, b=r.a, via=tuple(reversed(r.via)), n_fwd=r.n_bwd, n_bwd=r.n_fwd)


def _collinear(p, q, s) -> bool:
    ax, ay = q[0] - p[0], q[1] - p[1]
    bx, by = s[0] - q[0], s[1] - q[1]
    return abs(ax * by - ay * bx) < 1e-6 * math.hypot(ax, ay) * math.hypot(bx, by) and (
        ax * bx + ay * by > 0)


def contract(nodes: dict[str, tuple[float, float]], roads: list[RoadSpec],
             bend_radius: float = 25.0) -> list[RoadSpec]:
    """Merge the two roads at every node of degree 2 into one road through it.

    The merged road keeps the first road's cross-section and speed; a
    non-collinear node becomes a ``via`` bend of radius ``bend_radius``.
    """
    roads = list(roads)
    while True:
        deg: dict[str, list[int]] = {}
        for k, r in enumerate(roads):
            deg.setdefault(r.a, []).append(k)
            deg.setdefault(r.b, []).append(k)
        two = sorted(n for n, ks in deg.items() if len(ks) == 2 and ks[0] != ks[1])
        if not two:
            return roads
        n = two[0]
        k0, k1 = deg[n]
        r0 = roads[k0] if roads[k0].b == n else reverse_road(roads[k0])
        r1 = roads[k1] if roads[k1].a == n else reverse_road(roads[k1])
        before = r0.via[-1] if r0.via else nodes[r0.a]
        after = r1.via[0] if r1.via else nodes[r1.b]
        mid = () if _collinear(before, nodes[n], after) else (nodes[n],)
        merged = replace(r0, b=r1.b, via=r0.via + mid + r1.via,
                         bend_radius=r0.bend_radius or r1.bend_radius or (
                             bend_radius if mid else None))
        roads = [r for k, r in enumerate(roads) if k not in (k0, k1)] + [merged]


def grid_recipe(nx: int, ny: int, xs: list[float], ys: list[float], *,
                control: Callable[[int, int], JunctionControl],
                street: Callable[[str, int, int, int, int], RoadSpec],
                corner_radius: float = 25.0,
                keep_edge: Callable[[int, int, int, int], bool] | None = None,
                stop_arms: Callable[[int, int, list[RoadSpec]], list[str]] | None = None,
                prefix: str = ""):
    """Junctions and roads of a (possibly gappy) grid.

    Args:
        nx, ny: nodes per row / column (>= 3).
        xs, ys: node coordinates along x (len nx) and y (len ny), m.
        control: control of the junction at (i, j).
        street: ``street(name, i0, j0, i1, j1)`` -> RoadSpec template for the road
            between nodes (i0, j0) and (i1, j1) (its ``a``/``b``/``via`` are set here).
        corner_radius: radius of the bends where two roads meet at a node, m.
        keep_edge: optional filter of lattice edges (default: all edges).
        stop_arms: optional ``(i, j, roads at the node, their unit directions
            from the node) -> road names`` with a stop sign at UNCONTROLLED
            junctions (two-way stops).
        prefix: prepended to junction and road names (several grids in a town).
    """
    nodes = {f"{prefix}{jname(i, j)}": (xs[i], ys[j]) for j in range(ny) for i in range(nx)}
    where = {f"{prefix}{jname(i, j)}": (i, j) for j in range(ny) for i in range(nx)}
    roads: list[RoadSpec] = []

    def add(i0, j0, i1, j1):
        if keep_edge is not None and not keep_edge(i0, j0, i1, j1):
            return
        name = f"{prefix}r{len(roads)}"
        spec = street(name, i0, j0, i1, j1)
        roads.append(replace(spec, name=name, a=f"{prefix}{jname(i0, j0)}",
                             b=f"{prefix}{jname(i1, j1)}", via=()))

    for j in range(ny):
        for i in range(nx - 1):
            add(i, j, i + 1, j)
    for i in range(nx):
        for j in range(ny - 1):
            add(i, j, i, j + 1)
    roads = contract(nodes, roads, corner_radius)
    return grid_junctions(nodes, roads, where, control, stop_arms), roads


def grid_junctions(nodes, roads, where, control, stop_arms=None) -> list[JunctionSpec]:
    """JunctionSpecs for the nodes where three or more roads meet."""
    at: dict[str, list[RoadSpec]] = {}
    for r in roads:
        at.setdefault(r.a, []).append(r)
        at.setdefault(r.b, []).append(r)
    specs = []
    for name in sorted(at, key=lambda n: (where[n][1], where[n][0])):
        if len(at[name]) < 3:
            raise ValueError(f"grid node {name} has {len(at[name])} roads (dead end)")
        i, j = where[name]
        dirs = []
        for r in at[name]:
            other = (r.via[0] if r.via else nodes[r.b]) if r.a == name else (
                r.via[-1] if r.via else nodes[r.a])
            dx, dy = other[0] - nodes[name][0], other[1] - nodes[name][1]
            dirs.append((dx / math.hypot(dx, dy), dy / math.hypot(dx, dy)))
        stops = tuple(stop_arms(i, j, at[name], dirs)) if stop_arms else ()
        specs.append(JunctionSpec(name, nodes[name], control(i, j), stops))
    return specs
