"""Recipes of the named towns (one function per town) and the registry.

| town   | character                                                                   |
|--------|-----------------------------------------------------------------------------|
| town01 | small two-lane grid, 5 x 5 nodes, 130 m blocks; signals, an all-way stop     |
| town02 | small two-lane "brick" town: mostly T-junctions, two-way stops               |
| town03 | grid with a central roundabout, avenues, signals and stops                   |
| town04 | small town + highway bypass loop (2 lanes/dir) with on/off ramps and merges  |
| town05 | held-out evaluation town: large mixed grid, 2-lane avenues + 1-lane streets  |
| town06 | long 3-lane highway bypass with two interchange pairs, 3-lane avenues        |
| town07 | rural: two villages joined by curving country roads, stop-sign junctions     |
| town08 | multi-lane urban grid: 2 lanes per direction everywhere, 50 km/h             |
| town09 | dense downtown: 7 x 7 nodes, 75 m blocks, tall buildings                     |
| town10 | irregular downtown: uneven blocks and a diagonal avenue (5-arm junctions)    |
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from harness.world.layout import JunctionControl as JC
from harness.world.map import TownMap
from harness.world.towns.assemble import assemble
from harness.world.towns.grid import grid_recipe, jname
from harness.world.towns.specs import KMH, JunctionSpec, RoadSpec


def street(n: int = 1, kmh: float = 30.0, **kw) -> RoadSpec:
    """Template of a two-way urban street with ``n`` lanes per direction."""
    return RoadSpec("", "", "", n_fwd=n, n_bwd=n, speed=kmh * KMH, **kw)


def minor_arms(i: int, j: int, roads_at: list[RoadSpec], dirs) -> list[str]:
    """Roads that get a stop sign at a two-way-stop junction: those slower than
    the fastest road; else the stem of a T (the arm with no opposite arm); else
    the most north-south pair."""
    top = max(r.speed for r in roads_at)
    slow = [r.name for r in roads_at if r.speed < top - 1e-6]
    if slow:
        return slow

    def opposite(k):
        return any(dirs[k][0] * d[0] + dirs[k][1] * d[1] < -0.9 for d in dirs)

    stems = [r.name for k, r in enumerate(roads_at) if not opposite(k)]
    return stems or [r.name for k, r in enumerate(roads_at) if abs(dirs[k][1]) > 0.7]


def _with(junctions: list[JunctionSpec], name: str, **kw) -> list[JunctionSpec]:
    return [replace(j, **kw) if j.name == name else j for j in junctions]


def town01() -> TownMap:
    n = 5
    xs = [130.0 * i for i in range(n)]

    def control(i, j):
        if (i, j) == (2, 2):
            return JC.STOP
        if 0 < i < n - 1 and 0 < j < n - 1:
            return JC.SIGNAL
        return JC.SIGNAL if (i + j) % 4 == 0 else JC.UNCONTROLLED

    def road(name, i0, j0, i1, j1):
        ring = (i0 == i1 and i0 in (0, n - 1)) or (j0 == j1 and j0 in (0, n - 1))
        return street(1, 40 if ring else 30)

    junctions, roads = grid_recipe(n, n, xs, xs, control=control, street=road,
                                   stop_arms=minor_arms)
    return assemble("town01", junctions, roads)


def town02() -> TownMap:
    nx, ny = 6, 5
    xs, ys = [110.0 * i for i in range(nx)], [95.0 * j for j in range(ny)]

    def keep(i0, j0, i1, j1):
        return j0 == j1 or i0 in (0, 2, nx - 1) or (i0 + j0) % 2 == 0

    def control(i, j):
        if i == 2 and 0 < j < ny - 1:
            return JC.SIGNAL if j != 2 else JC.STOP
        return JC.SIGNAL if (i, j) in ((4, 2), (0, 2)) else JC.UNCONTROLLED

    def road(name, i0, j0, i1, j1):
        return street(1, 40 if j0 == j1 and j0 in (0, ny - 1) else 30)

    junctions, roads = grid_recipe(nx, ny, xs, ys, control=control, street=road,
                                   keep_edge=keep, stop_arms=minor_arms)
    return assemble("town02", junctions, roads, parking_fraction=0.45)


def town03() -> TownMap:
    n = 5
    xs = [0.0, 150.0, 310.0, 470.0, 620.0]

    def control(i, j):
        if (i, j) == (2, 2):
            return JC.UNCONTROLLED  # roundabout
        if (i, j) in ((1, 3), (3, 1)):
            return JC.STOP
        return JC.SIGNAL if 0 < i < n - 1 and 0 < j < n - 1 or (i + j) % 2 else JC.UNCONTROLLED

    def road(name, i0, j0, i1, j1):
        avenue = (j0 == j1 == 1) and not ({i0, i1} & {0, n - 1})
        return street(2, 50) if avenue else street(1, 40 if 2 in (i0, j0) else 30)

    junctions, roads = grid_recipe(n, n, xs, xs, control=control, street=road,
                                   stop_arms=minor_arms)
    junctions = _with(junctions, jname(2, 2), ring_radius=20.0, stop_arms=())
    return assemble("town03", junctions, roads)


def town05() -> TownMap:
    """Held-out evaluation town: 6 x 6 nodes over 800 x 760 m; avenues (2 lanes
    per direction, 50 km/h) on row 2 and column 3; 1-lane streets elsewhere."""
    n = 6
    xs = [0.0, 160.0, 320.0, 480.0, 640.0, 800.0]
    ys = [0.0, 150.0, 300.0, 460.0, 610.0, 760.0]

    def is_avenue(i0, j0, i1, j1):
        return (j0 == j1 == 2) or (i0 == i1 == 3)

    def control(i, j):
        if i == 3 or j == 2:
            return JC.SIGNAL
        if (i, j) in ((1, 1), (4, 4), (1, 4)):
            return JC.STOP
        if 0 < i < n - 1 and 0 < j < n - 1:
            return JC.SIGNAL if (i + j) % 2 else JC.UNCONTROLLED
        return JC.UNCONTROLLED if (i + j) % 2 else JC.SIGNAL

    def road(name, i0, j0, i1, j1):
        if is_avenue(i0, j0, i1, j1):
            return street(2, 50, parking=False)
        ring = (i0 == i1 and i0 in (0, n - 1)) or (j0 == j1 and j0 in (0, n - 1))
        return street(1, 40 if ring else 30)

    junctions, roads = grid_recipe(n, n, xs, ys, control=control, street=road,
                                   stop_arms=minor_arms)
    return assemble("town05", junctions, roads, parking_fraction=0.3)


def town08() -> TownMap:
    n = 5
    xs = [170.0 * i for i in range(n)]

    def control(i, j):
        if (i, j) in ((0, 1), (4, 3), (1, 4)):
            return JC.UNCONTROLLED
        return JC.SIGNAL

    def road(name, i0, j0, i1, j1):
        ring = (i0 == i1 and i0 in (0, n - 1)) or (j0 == j1 and j0 in (0, n - 1))
        return street(2, 40 if ring else 50)

    junctions, roads = grid_recipe(n, n, xs, xs, control=control, street=road,
                                   stop_arms=minor_arms,
                                   corner_radius=35.0)
    return assemble("town08", junctions, roads, parking_fraction=0.25)


def town09() -> TownMap:
    n = 7
    xs = [78.0 * i for i in range(n)]

    def control(i, j):
        if (i + 2 * j) % 5 == 0 and 0 < i < n - 1 and 0 < j < n - 1:
            return JC.STOP
        if 0 < i < n - 1 and 0 < j < n - 1:
            return JC.SIGNAL
        return JC.UNCONTROLLED if (i + j) % 2 else JC.SIGNAL

    def road(name, i0, j0, i1, j1):
        if (j0 == j1 == 3) or (i0 == i1 == 3):
            return street(2, 40, parking=False, sidewalk=4.0)
        return street(1, 30, sidewalk=4.0, verge=1.0)

    junctions, roads = grid_recipe(n, n, xs, xs, control=control, street=road,
                                   stop_arms=minor_arms,
                                   corner_radius=18.0)
    return assemble("town09", junctions, roads, parking_fraction=0.5, building_density=1.0)


def town10() -> TownMap:
    xs = [0.0, 95.0, 215.0, 300.0, 430.0, 540.0]
    ys = [0.0, 125.0, 205.0, 335.0, 430.0]

    def control(i, j):
        if (i, j) in ((3, 2), (1, 3)):
            return JC.STOP
        if 0 < i < 5 and 0 < j < 4:
            return JC.SIGNAL
        return JC.UNCONTROLLED if (i + j) % 2 else JC.SIGNAL

    def road(name, i0, j0, i1, j1):
        if j0 == j1 == 2:
            return street(2, 50, parking=False)
        return street(1, 30)

    junctions, roads = grid_recipe(6, 5, xs, ys, control=control, street=road,
                                   stop_arms=minor_arms)
    diag = replace(street(1, 40, parking=False), name="diag0", a=jname(1, 3), b=jname(2, 4))
    diag2 = replace(street(1, 40, parking=False), name="diag1", a=jname(3, 0), b=jname(4, 1))
    return assemble("town10", junctions, roads + [diag, diag2])


def mini(lanes: int = 1) -> TownMap:
    """A 3 x 3-node grid used by tests (not in ``TOWN_NAMES``).

    Nodes at x, y in {0, 100, 200}; corners are bends, so J11 at (100, 100) is
    the only 4-way (SIGNAL), J10 at (100, 0) an all-way STOP, the other Ts are
    SIGNAL. One lane per direction, 3.5 m wide, 2.5 m shoulder: road half-width
    6 m, and every junction mouth sits d = 6.5 + 1.75 = 8.25 m from the centre.
    ``lanes=2`` gives the same grid with two lanes per direction (d = 11.75 m).
    """
    xs = [0.0, 100.0, 200.0]
    junctions, roads = grid_recipe(
        3, 3, xs, xs, control=lambda i, j: JC.STOP if (i, j) == (1, 0) else JC.SIGNAL,
        street=lambda name, *a: RoadSpec(name, "", "", n_fwd=lanes, n_bwd=lanes))
    return assemble("mini" if lanes == 1 else f"mini{lanes}", junctions, roads)


def _registry() -> dict[str, Callable[[], TownMap]]:
    from harness.world.towns.highway import town04, town06
    from harness.world.towns.rural import town07

    return {"town01": town01, "town02": town02, "town03": town03, "town04": town04,
            "town05": town05, "town06": town06, "town07": town07, "town08": town08,
            "town09": town09, "town10": town10}


RECIPES: dict[str, Callable[[], TownMap]] = _registry()
