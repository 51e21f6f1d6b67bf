"""Recipes of the named towns (one function per town)."""

from __future__ import annotations

from collections.abc import Callable

from harness.world.layout import JunctionControl as JC
from harness.world.map import TownMap
from harness.world.towns.assemble import assemble
from harness.world.towns.builder import KMH, RoadSpec
from harness.world.towns.grid import grid_recipe


def town01() -> TownMap:
    """Small two-lane town: 5 x 5 grid of 130 m blocks; 3 x 3 signalised 4-way
    junctions (the centre one an all-way stop), T-junctions on the ring with
    stop signs on the side streets, 30 km/h streets, 40 km/h ring."""
    n = 5
    xs = [130.0 * i for i in range(n)]

    def control(i, j):
        if (i, j) == (2, 2):
            return JC.STOP
        if 0 < i < n - 1 and 0 < j < n - 1:
            return JC.SIGNAL
        return JC.SIGNAL if (i + j) % 4 == 0 else JC.UNCONTROLLED

    def street(name, i0, j0, i1, j1):
        ring = (i0 == i1 and i0 in (0, n - 1)) or (j0 == j1 and j0 in (0, n - 1)) or (
            i0 != i1 and j0 != j1)
        return RoadSpec(name, "", "", speed=(40 if ring else 30) * KMH)

    junctions, roads = grid_recipe(n, n, xs, xs, control=control, street=street)
    by_name = {r.name: r for r in roads}
    fixed = []
    for js in junctions:
        if js.control == JC.UNCONTROLLED:
            stems = [r.name for r in roads if js.name in (r.a, r.b) and by_name[r.name].speed
                     < 35 * KMH]
            js = type(js)(js.name, js.xy, js.control, tuple(stems))
        fixed.append(js)
    return assemble("town01", fixed, roads)


def mini() -> TownMap:
    """A 3 x 3-node grid used by tests (not in ``TOWN_NAMES``).

    Nodes at x, y in {0, 100, 200}; corners are bends, so J11 at (100, 100) is
    the only 4-way (SIGNAL), J10 at (100, 0) an all-way STOP, the other Ts are
    SIGNAL. One lane per direction, 3.5 m wide, 2.5 m shoulder: road half-width
    6 m, and every junction mouth sits d = 6.5 + 1.75 = 8.25 m from the centre.
    """
    xs = [0.0, 100.0, 200.0]
    junctions, roads = grid_recipe(
        3, 3, xs, xs, control=lambda i, j: JC.STOP if (i, j) == (1, 0) else JC.SIGNAL,
        street=lambda name, *a: RoadSpec(name, "", ""))
    return assemble("mini", junctions, roads)


RECIPES: dict[str, Callable[[], TownMap]] = {
    "town01": town01,
}
