"""Highway towns: a town grid plus a dual-carriageway bypass loop.

Everything is at grade (the world is 2-D), so the highway is a "U" loop: it
leaves the town's east edge on row ``y1``, runs east, turns round and comes
back on row ``y2`` into the town again. Between the two legs a service road
runs east from the town; interchanges connect it to the inner carriageways
with one-way ramps:

* a diverge junction (off-ramp) where the ramp leaves the carriageway to the
  right at about 20 deg, and a merge junction (on-ramp) where it joins from
  the right; both are UNCONTROLLED junctions with ``max_turn_deg`` = 60, so
  no movement crosses the median, and the on-ramp feeds the outer lane;
* the ramps end at the service road's junctions (signals or stops).

A vehicle can loop: town -> highway -> town, or leave at any interchange.
"""

from __future__ import annotations

from dataclasses import replace

from harness.world.layout import JunctionControl as JC
from harness.world.map import TownMap
from harness.world.towns.assemble import assemble
from harness.world.towns.grid import grid_recipe, jname
from harness.world.towns.specs import KMH, JunctionSpec, RoadSpec


def highway_road(name: str, a: str, b: str, lanes: int, via=(), kmh: float = 90.0) -> RoadSpec:
    """A dual carriageway: ``lanes`` per direction, 3 m median, 3 m shoulders."""
    return RoadSpec(name, a, b, via=tuple(via), n_fwd=lanes, n_bwd=lanes, lane_width=3.75,
                    speed=kmh * KMH, median=3.0, shoulder=3.0, sidewalk=0.0, verge=6.0,
                    parking=False, buildings=False, bend_radius=150.0 if via else None)


def ramp(name: str, a: str, b: str, via) -> RoadSpec:
    """A one-lane one-way ramp from ``a`` to ``b``."""
    return RoadSpec(name, a, b, via=tuple(via), n_fwd=1, n_bwd=0, lane_width=4.0,
                    speed=60 * KMH, shoulder=2.0, sidewalk=0.0, verge=3.0, parking=False,
                    buildings=False)


def interchange(name: str, xy) -> JunctionSpec:
    """A highway merge or diverge junction."""
    return JunctionSpec(name, xy, JC.UNCONTROLLED, crosswalks=False, max_turn_deg=60.0,
                        min_radius=20.0)


def bypass(prefix: str, town_mid: str, town_west_y1: str, town_west_y2: str, *,
           y1: float, y2: float, x_end: float, lanes: int,
           pairs: list[tuple[float, float]], service: RoadSpec):
    """Junctions and roads of a U-shaped bypass (see the module docstring).

    Args:
        prefix: prepended to the names of the bypass's junctions and roads.
        town_mid: town junction on the town's east edge, half way between the
            legs, where the service road starts.
        town_west_y1, town_west_y2: town junctions on the east edge at y1 and y2.
        y1, y2: y of the two legs; x_end: x of the loop's far end, m.
        lanes: lanes per direction on the highway.
        pairs: (x_left, x_right) of each pair of service-road junctions with ramps.
        service: template of the service road.
    """
    p = prefix
    ym = (y1 + y2) / 2
    junctions: list[JunctionSpec] = []
    roads: list[RoadSpec] = []
    leg1: list[tuple[float, str]] = []  # (x, junction) on y1
    leg2: list[tuple[float, str]] = []
    service_nodes = [town_mid]
    for k, (xl, xr) in enumerate(pairs):
        sl, sr = f"{p}S{2 * k}", f"{p}S{2 * k + 1}"
        junctions += [JunctionSpec(sl, (xl, ym), JC.SIGNAL),
                      JunctionSpec(sr, (xr, ym), JC.STOP if k == len(pairs) - 1 else JC.SIGNAL)]
        service_nodes += [sl, sr]
        x_off2, x_on1 = f"{p}X{k}d2", f"{p}X{k}m1"
        x_off1, x_on2 = f"{p}X{k}d1", f"{p}X{k}m2"
        junctions += [interchange(x_off2, (xl - 200, y2)), interchange(x_on1, (xl - 50, y1)),
                      interchange(x_off1, (xr + 150, y1)), interchange(x_on2, (xr + 200, y2))]
        leg1 += [(xl - 50, x_on1), (xr + 150, x_off1)]
        leg2 += [(xl - 200, x_off2), (xr + 200, x_on2)]
        s2 = 1 if y2 > y1 else -1
        roads += [ramp(f"{p}off{k}b", x_off2, sl, [(xl - 80, y2 - s2 * 45)]),
                  ramp(f"{p}on{k}a", sl, x_on1, [(xl + 70, y1 + s2 * 45)]),
                  ramp(f"{p}off{k}a", x_off1, sr, [(xr + 30, y1 + s2 * 45)]),
                  ramp(f"{p}on{k}b", sr, x_on2, [(xr + 80, y2 - s2 * 45)])]
    for k in range(len(service_nodes) - 1):
        roads.append(replace(service, name=f"{p}svc{k}", a=service_nodes[k],
                             b=service_nodes[k + 1], via=()))
    chain1 = [town_west_y1] + [n for _, n in sorted(leg1)]
    chain2 = [n for _, n in sorted(leg2, reverse=True)] + [town_west_y2]
    for k in range(len(chain1) - 1):
        roads.append(highway_road(f"{p}w1_{k}", chain1[k], chain1[k + 1], lanes))
    roads.append(highway_road(f"{p}loop", chain1[-1], chain2[0], lanes,
                              via=[(x_end, y1), (x_end, y2)]))
    for k in range(len(chain2) - 1):
        roads.append(highway_road(f"{p}w2_{k}", chain2[k], chain2[k + 1], lanes))
    return junctions, roads


def _town_grid(n: int, spacing: float, avenue_rows: tuple[int, ...], avenue_lanes: int,
               avenue_kmh: float):
    xs = [spacing * i for i in range(n)]

    def control(i, j):
        if (i + j) % 3 == 0 and 0 < i < n - 1 and 0 < j < n - 1:
            return JC.STOP
        if 0 < i < n - 1 and 0 < j < n - 1 or j in avenue_rows:
            return JC.SIGNAL
        return JC.UNCONTROLLED if (i + j) % 2 else JC.SIGNAL

    def road(name, i0, j0, i1, j1):
        if j0 == j1 and j0 in avenue_rows:
            return RoadSpec("", "", "", n_fwd=avenue_lanes, n_bwd=avenue_lanes,
                            speed=avenue_kmh * KMH, parking=False)
        return RoadSpec("", "", "", speed=30 * KMH)

    from harness.world.towns.catalog import minor_arms

    return grid_recipe(n, n, xs, xs, control=control, street=road, stop_arms=minor_arms), xs


def town04() -> TownMap:
    """Town (5 x 5 nodes, 150 m) with a 2-lane highway bypass loop to the east."""
    (junctions, roads), xs = _town_grid(5, 150.0, (1, 3), 2, 50.0)
    hj, hr = bypass("H", jname(4, 2), jname(4, 1), jname(4, 3), y1=150.0, y2=450.0,
                    x_end=1550.0, lanes=2, pairs=[(900.0, 1100.0)],
                    service=RoadSpec("", "", "", speed=40 * KMH))
    return assemble("town04", junctions + hj, roads + hr, parking_fraction=0.3)


def town06() -> TownMap:
    """Long 3-lane highway bypass with two interchange pairs, 3-lane avenues."""
    (junctions, roads), xs = _town_grid(5, 160.0, (1, 3), 3, 60.0)
    hj, hr = bypass("H", jname(4, 2), jname(4, 1), jname(4, 3), y1=160.0, y2=480.0,
                    x_end=2600.0, lanes=3, pairs=[(950.0, 1150.0), (1700.0, 1900.0)],
                    service=RoadSpec("", "", "", speed=50 * KMH))
    return assemble("town06", junctions + hj, roads + hr, parking_fraction=0.25,
                    building_density=0.7)
