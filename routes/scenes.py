"""Where scenario events go on a generated route (used by :mod:`routes.generate`).

Each kind has its own kind of place, read off the route's junction crossings and the road
stretches between them:

| kind | placed | trigger (arc length) |
|---|---|---|
| ``pedestrian_in_turn`` | a LEFT/RIGHT movement through a junction | 20 m before the junction |
| ``red_light_runner`` | a signalised junction | 40 m before the junction |
| ``unsignalised_crossing`` | a stop-sign or uncontrolled junction | 40 m before the junction |
| ``leading_brake`` | a stretch of >= 70 m without junctions | 10 m into the stretch |
| ``lane_obstacle`` | a stretch of >= 90 m | 15 m into the stretch |
| ``pedestrian_behind_parked`` | a parking spot <= 5 m from a >= 70 m stretch | 35 m before it |

(CARLA places Scenarios 1-10 at trigger points of the town's scenario file and matches
them to the route; we place the analogues at the matching places of our routes.)
Events are at least ``MIN_GAP_M`` apart; kinds are balanced (the least-used kind that
has a free place goes next).
"""

from __future__ import annotations

import math

import numpy as np

from harness.world.map import TownMap
from routes.walk import TURNS, Route

MIN_GAP_M = 50.0
"""Least distance between two scenario triggers on a route, m."""
END_CLEARANCE_M = 30.0
"""No trigger closer than this to the route's end, m (the event needs room to play)."""
START_CLEARANCE_M = 5.0
"""No trigger closer than this to the route's start, m."""
PARKED_RADIUS_M = 5.0
"""A parking spot this close to the route counts as beside it, m."""


def _stretches(route: Route) -> list[tuple[float, float]]:
    """Road stretches between junctions, as (start, end) arc lengths."""
    edges = [0.0]
    for c in route.crossings:
        edges += [c.s_in, c.s_out]
    edges.append(route.length_m)
    return [(edges[i], edges[i + 1]) for i in range(0, len(edges), 2)]


def _parked_spot(town: TownMap, route: Route, a: float, b: float) -> float | None:
    """Arc length of the first parking spot beside the route within [a, b], or None."""
    if len(town.parking_spots) == 0:
        return None
    pts = route.dense.points
    i0, i1 = int(math.ceil(a)), int(math.floor(b))
    if i1 <= i0:
        return None
    seg = pts[i0:i1 + 1]  # (M, 2): the dense route is 1 m spaced, index ~ arc length
    spots = np.asarray(town.parking_spots)[:, :2]  # (P, 2)
    lo, hi = seg.min(axis=0) - PARKED_RADIUS_M, seg.max(axis=0) + PARKED_RADIUS_M
    near = spots[((spots >= lo) & (spots <= hi)).all(axis=1)]
    if len(near) == 0:
        return None
    d = np.linalg.norm(seg[:, None, :] - near[None, :, :], axis=2)  # (M, Q)
    hits = np.flatnonzero(d.min(axis=1) <= PARKED_RADIUS_M)
    return float(i0 + hits[0]) if len(hits) else None


def candidates(town: TownMap, route: Route) -> list[tuple[str, float]]:
    """Every (kind, trigger_s) place the route offers, in route order."""
    out: list[tuple[str, float]] = []
    for c in route.crossings:
        if c.command in TURNS:
            out.append(("pedestrian_in_turn", c.s_in - 20.0))
        if c.control == "signal":
            out.append(("red_light_runner", c.s_in - 40.0))
        else:
            out.append(("unsignalised_crossing", c.s_in - 40.0))
    for a, b in _stretches(route):
        if b - a >= 70.0:
            out.append(("leading_brake", a + 10.0))
            spot = _parked_spot(town, route, a + 35.0, b - 10.0)
            if spot is not None:
                out.append(("pedestrian_behind_parked", spot - 35.0))
        if b - a >= 90.0:
            out.append(("lane_obstacle", a + 15.0))
    top = route.length_m - END_CLEARANCE_M
    return sorted(((k, round(s, 1)) for k, s in out if START_CLEARANCE_M <= s <= top),
                  key=lambda ks: ks[1])


def place_scenarios(town: TownMap, route: Route, rng: np.random.Generator, count: int,
                    must: tuple[str, ...] = ()) -> list[dict]:
    """Pick up to ``count`` scenario events (at least the kinds in ``must``, if the route
    has a place for them), as suite-file entries sorted by trigger."""
    free = candidates(town, route)
    order = rng.permutation(len(free))
    chosen: list[tuple[str, float]] = []
    used: dict[str, int] = {}

    def fits(s: float) -> bool:
        return all(abs(s - t) >= MIN_GAP_M for _, t in chosen)

    for kind in must:
        for i in order:
            k, s = free[i]
            if k == kind and fits(s):
                chosen.append((k, s))
                used[k] = used.get(k, 0) + 1
                break
    while len(chosen) < count:
        best = None
        for i in order:
            k, s = free[i]
            if fits(s) and (best is None or used.get(k, 0) < used.get(best[0], 0)):
                best = (k, s)
        if best is None:
            break
        chosen.append(best)
        used[best[0]] = used.get(best[0], 0) + 1
    return [{"kind": k, "trigger_s": s, "params": {}} for k, s in sorted(chosen,
                                                                         key=lambda x: x[1])]
