"""IDM acceleration and the MOBIL lane-change choice of background vehicles.

Both are plain functions of a vehicle's own :class:`~harness.world.config.DriverParams`
(never highway-env's class attributes). IDM: Treiber, Hennecke & Helbing (2000); MOBIL:
Kesting, Treiber & Helbing (2007), with the gaps measured along our lane graph.
"""

from __future__ import annotations

import math
from typing import Any

from harness.world.config import DriverParams
from harness.world.layout import LaneIndex
from harness.world.occupancy import Occupant, TickContext, follower_along

_INF = math.inf


def idm_accel(p: DriverParams, v: float, v0: float, gap: float = _INF,
              dv: float = 0.0, s0: float | None = None) -> float:
    """IDM acceleration (m/s^2) at speed ``v`` with desired speed ``v0``, bumper gap
    ``gap`` (m) to a leader approached at ``dv = v - v_leader`` (m/s)."""
    if v0 > 0:
        a = p.comfort_acc_max * (1.0 - (max(v, 0.0) / v0) ** p.delta)
    else:
        a = -p.max_decel if v > 0 else 0.0
    if gap < _INF:
        root_ab = 2.0 * math.sqrt(p.comfort_acc_max * p.comfort_decel)
        s_star = (p.jam_distance if s0 is None else s0) + max(
            0.0, v * p.time_headway + v * dv / root_ab)
        a -= p.comfort_acc_max * (s_star / max(gap, 0.05)) ** 2
    return a


def gap_speed(o: Occupant | None, s: float, half: float) -> tuple[float, float]:
    """(bumper gap, speed) of a leader ``o`` ahead of centre ``s``; (inf, 0) if none."""
    if o is None:
        return _INF, 0.0
    return o.s - o.half_length - s - half, o.speed


def choose_lane(vehicle: Any, ctx: TickContext, v0: float) -> LaneIndex | None:
    """The neighbour lane MOBIL picks for ``vehicle`` (a background vehicle with
    ``params``, ``lane_index``, ``s``, ``speed``, ``position``, ``graph``), or None.

    A side lane is a candidate when it is not in a junction, its new leader is more than
    ``jam_distance + 2`` m ahead, and its new follower keeps ``jam_distance + 1`` m and
    need not brake harder than ``lane_change_max_braking``. The gain is the own IDM
    acceleration change plus ``politeness`` times the new follower's braking; the best
    gain above ``lane_change_min_gain`` wins.
    """
    p, occ, graph = vehicle.params, ctx.occupancy, vehicle.graph
    half, v = 0.5 * vehicle.LENGTH, vehicle.speed
    gap_o, v_o = gap_speed(occ.first_ahead(vehicle.lane_index, vehicle.s, vehicle.id),
                           vehicle.s, half)
    a_old = idm_accel(p, v, v0, gap_o, v - v_o)
    best, best_gain = None, p.lane_change_min_gain
    for side in (ctx.town_map.left_neighbour(vehicle.lane_index),
                 ctx.town_map.right_neighbour(vehicle.lane_index)):
        if side is None or graph.junction_of(side) is not None:
            continue
        s2 = float(graph.info(side).lane.local_coordinates(vehicle.position)[0])
        gap_l, v_l = gap_speed(occ.first_ahead(side, s2, vehicle.id), s2, half)
        if gap_l < p.jam_distance + 2.0:
            continue
        gain = idm_accel(p, v, v0, gap_l, v - v_l) - a_old
        back = follower_along(occ, graph, side, s2, vehicle.id)
        if back is not None:
            new_foll = back[1]
            gap_f = back[0] - half - new_foll.half_length
            fp = getattr(new_foll.obj, "params", None)
            fp = fp if isinstance(fp, DriverParams) else p  # the ego: our own parameters
            if gap_f < fp.jam_distance + 1.0:
                continue
            a_f = idm_accel(fp, new_foll.speed, max(new_foll.speed, 1.0), gap_f,
                            new_foll.speed - v)
            if a_f < -p.lane_change_max_braking:
                continue
            gain += p.politeness * min(a_f, 0.0)
        if gain > best_gain:
            best, best_gain = side, gain
    return best
