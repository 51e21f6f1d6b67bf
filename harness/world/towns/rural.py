"""Rural town (town07): two villages joined by curving country roads.

Country roads: one lane per direction, 60 km/h, 1 m shoulders, no sidewalks,
wide grass verges, sparse farm buildings; their junctions are two-way stops
(the minor road stops) and one all-way stop. The villages are small grids
with sidewalks, crosswalks, parking, a signalised junction and stop signs.
"""

from __future__ import annotations

from harness.world.layout import JunctionControl as JC
from harness.world.map import TownMap
from harness.world.towns.assemble import assemble
from harness.world.towns.grid import grid_recipe, jname
from harness.world.towns.specs import KMH, JunctionSpec, RoadSpec


def country(name: str, a: str, b: str, via, kmh: float = 60.0) -> RoadSpec:
    """A curving two-lane country road through ``via`` points."""
    return RoadSpec(name, a, b, via=tuple(via), speed=kmh * KMH, shoulder=1.0, sidewalk=0.0,
                    verge=5.0, parking=False, buildings=True)


def _village(prefix: str, nx: int, ny: int, x0: float, y0: float, dx: float, dy: float,
             signal_at: tuple[int, int]):
    xs = [x0 + dx * i for i in range(nx)]
    ys = [y0 + dy * j for j in range(ny)]

    def control(i, j):
        if (i, j) == signal_at:
            return JC.SIGNAL
        if 0 < i < nx - 1 and 0 < j < ny - 1:
            return JC.STOP
        return JC.UNCONTROLLED

    from harness.world.towns.catalog import minor_arms

    return grid_recipe(nx, ny, xs, ys, control=control,
                       street=lambda *a: RoadSpec("", "", "", speed=30 * KMH),
                       stop_arms=minor_arms, prefix=prefix)


def town07() -> TownMap:
    """Villages A (SW) and B (NE) and three country junctions R1, R2, R4."""
    ja, ra = _village("A", 4, 3, 0.0, 0.0, 110.0, 100.0, (1, 1))
    jb, rb = _village("B", 3, 3, 1100.0, 900.0, 110.0, 100.0, (1, 1))
    a_east, a_top = f"A{jname(3, 1)}", f"A{jname(1, 2)}"
    b_left, b_bottom = f"B{jname(0, 1)}", f"B{jname(1, 0)}"
    rural = [
        JunctionSpec("R1", (900.0, 100.0), JC.UNCONTROLLED, stop_arms=("c_r1_r2", "c_a_r1s"),
                     crosswalks=False),
        JunctionSpec("R2", (800.0, 650.0), JC.STOP, crosswalks=False),
        JunctionSpec("R4", (1300.0, 600.0), JC.UNCONTROLLED, stop_arms=("c_r4_b",),
                     crosswalks=False),
    ]
    roads = [
        country("c_a_r1", a_east, "R1", [(520.0, 40.0), (700.0, 160.0)]),
        country("c_r1_r4", "R1", "R4", [(1100.0, 150.0), (1250.0, 350.0)]),
        country("c_r1_r2", "R1", "R2", [(950.0, 350.0), (850.0, 500.0)], kmh=50.0),
        country("c_r2_r4", "R2", "R4", [(1000.0, 760.0), (1200.0, 720.0)]),
        country("c_r2_a", "R2", a_top, [(600.0, 820.0), (350.0, 700.0), (150.0, 760.0),
                                         (110.0, 480.0)]),
        country("c_a_r1s", f"A{jname(2, 0)}", "R1",
                [(230.0, -90.0), (520.0, -110.0), (850.0, -70.0)], kmh=50.0),
        country("c_r2_b", "R2", b_left, [(850.0, 900.0)]),
        country("c_r4_b", "R4", b_bottom, [(1380.0, 800.0)], kmh=50.0),
    ]
    ja = [j if j.name != a_east else JunctionSpec(j.name, j.xy, JC.STOP) for j in ja]
    jb = [j if j.name != b_bottom else JunctionSpec(j.name, j.xy, JC.SIGNAL) for j in jb]
    return assemble("town07", ja + jb + rural, ra + rb + roads, parking_fraction=0.3,
                    building_density=0.5)
