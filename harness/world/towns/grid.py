"""Grid towns: an nx x ny lattice of junctions; the outer ring's corners are
rounded bends, so interior nodes are 4-way and border nodes T-junctions."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from harness.world.layout import JunctionControl
from harness.world.towns.builder import JunctionSpec, RoadSpec


def jname(i: int, j: int) -> str:
    """Readable junction name of grid node (column i, row j)."""
    return f"J{i}{j}"


def grid_recipe(nx: int, ny: int, xs: list[float], ys: list[float], *,
                control: Callable[[int, int], JunctionControl],
                street: Callable[[str, int, int, int, int], RoadSpec],
                corner_radius: float = 25.0, stop_arms: Callable | None = None):
    """Junctions and roads of a grid.

    Args:
        nx, ny: nodes per row / column (>= 3).
        xs, ys: node coordinates along x (len nx) and y (len ny), m.
        control: control of the junction at (i, j).
        street: ``street(name, i0, j0, i1, j1)`` -> RoadSpec template for the road
            between nodes (i0, j0) and (i1, j1); its ``a``/``b``/``via`` are set here.
        corner_radius: radius of the bends at the four corners, m.
        stop_arms: optional ``(i, j, [road names]) -> road names`` with stop signs
            at UNCONTROLLED junctions.
    """
    corners = {(0, 0), (nx - 1, 0), (0, ny - 1), (nx - 1, ny - 1)}
    juncs = {}
    for j in range(ny):
        for i in range(nx):
            if (i, j) not in corners:
                juncs[(i, j)] = (xs[i], ys[j])
    roads: list[RoadSpec] = []
    arms: dict[tuple[int, int], list[str]] = {k: [] for k in juncs}

    def add(n0, n1, via=()):
        name = f"r{len(roads)}"
        spec = street(name, *n0, *n1)
        roads.append(replace(spec, a=jname(*n0), b=jname(*n1), via=tuple(via),
                             bend_radius=corner_radius if via else None))
        arms[n0].append(name)
        arms[n1].append(name)

    for j in range(ny):
        for i in range(nx - 1):
            if (i, j) in juncs and (i + 1, j) in juncs:
                add((i, j), (i + 1, j))
    for i in range(nx):
        for j in range(ny - 1):
            if (i, j) in juncs and (i, j + 1) in juncs:
                add((i, j), (i, j + 1))
    for ci, cj in sorted(corners):
        ni = 1 if ci == 0 else nx - 2
        nj = 1 if cj == 0 else ny - 2
        add((ci, nj), (ni, cj), via=[(xs[ci], ys[cj])])
    specs = []
    for (i, j), xy in juncs.items():
        ctl = control(i, j)
        stops = tuple(stop_arms(i, j, arms[(i, j)])) if stop_arms else ()
        specs.append(JunctionSpec(jname(i, j), xy, ctl, stops))
    return specs, roads
