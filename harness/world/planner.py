"""Route planner: keypoints -> DenseRoute (1 m spacing, CARLA RoadOption per point).

1. Each keypoint is matched to the lanes nearest to it (all lanes within
   ``SNAP_TIE`` m of the nearest one, so overlapping connectors or a point on a
   centre line keep both readings).
2. Between consecutive keypoints, Dijkstra over lane states ``(lane, entry s)``
   finds the shortest path in metres. Moves: follow a successor (cost: rest of
   the lane) or change to a same-direction neighbour lane outside junctions
   (cost: ``LANE_CHANGE_LENGTH`` m of travel plus ``LANE_CHANGE_PENALTY`` m).
   The keypoint readings are chained with a Viterbi pass (shortest total).
3. The path is sampled, lane changes blended with a smoothstep over
   ``LANE_CHANGE_LENGTH`` m, and resampled at exactly 1 m.
4. Commands: points on a junction's lanes get LEFT / RIGHT / STRAIGHT from
   the heading change between entering and leaving that junction (30 deg
   threshold); lane-change stretches CHANGELANELEFT / CHANGELANERIGHT; the
   rest LANEFOLLOW.
"""

from __future__ import annotations

import heapq
import math
from typing import TYPE_CHECKING

import numpy as np

from harness.world.geometry import wrap_angle
from harness.world.layout import DenseRoute, LaneIndex, RoadOption

if TYPE_CHECKING:
    from harness.world.map import TownMap

SNAP_RADIUS = 20.0
"""A keypoint farther than this from every lane is an error, m."""
SNAP_TIE = 0.5
"""Lanes within this much of the nearest one are alternative readings, m."""
LANE_CHANGE_LENGTH = 20.0
"""Distance over which a lane change is done, m."""
LANE_CHANGE_PENALTY = 5.0
"""Extra cost of a lane change, m (prefers staying in lane on ties)."""
TURN_THRESHOLD = math.radians(30)

_Move = tuple  # ("lane", lane_index, s0, s1) | ("change", from_lane, to_lane, s0, s1_on_target)


def _readings(town: TownMap, xy: np.ndarray, k: int) -> list[tuple[LaneIndex, float]]:
    x, y = float(xy[0]), float(xy[1])
    found = []
    for idx in town.lanes_near((x, y), SNAP_RADIUS):
        lane = town.lane(idx)
        s, lat = lane.local_coordinates(np.array([x, y]))
        over = max(s - lane.length, 0.0) + max(-s, 0.0)
        found.append((math.hypot(lat, over), idx, min(max(float(s), 0.0), lane.length)))
    if not found:
        raise ValueError(f"{town.name}: keypoint {k} at ({x:.1f}, {y:.1f}) is more than "
                         f"{SNAP_RADIUS:.0f} m from every lane; move it onto a road")
    best = min(f[0] for f in found)
    return [(idx, s) for d, idx, s in sorted(found) if d <= best + SNAP_TIE]


def _leg(town: TownMap, a: tuple[LaneIndex, float], b: tuple[LaneIndex, float]):
    """(cost m, moves) of the shortest path from reading a to reading b, or None."""
    goal_lane, goal_s = b
    start = (a[0], round(a[1], 3))
    dist = {start: 0.0}
    back: dict = {start: None}
    heap = [(0.0, 0, start)]
    tie = 1
    done = set()
    while heap:
        cost, _, state = heapq.heappop(heap)
        if state in done:
            continue
        done.add(state)
        if state == "goal":
            break
        lane_idx, s_in = state
        length = town.lane(lane_idx).length
        nxt = []
        if lane_idx == goal_lane and s_in <= goal_s + 1e-6:
            nxt.append(("goal", goal_s - s_in, ("lane", lane_idx, s_in, goal_s)))
        for succ in town.successors(lane_idx):
            nxt.append(((succ, 0.0), length - s_in, ("lane", lane_idx, s_in, length)))
        if town.junction_of_lane(lane_idx) is None and length - s_in > LANE_CHANGE_LENGTH:
            for nb in (town.left_neighbour(lane_idx), town.right_neighbour(lane_idx)):
                if nb is None:
                    continue
                tgt = town.lane(nb)
                p = town.lane(lane_idx).position(s_in + LANE_CHANGE_LENGTH, 0.0)
                s_t = round(float(tgt.local_coordinates(p)[0]), 3)
                if 0.0 <= s_t <= tgt.length:
                    nxt.append(((nb, s_t), LANE_CHANGE_LENGTH + LANE_CHANGE_PENALTY,
                                ("change", lane_idx, nb, s_in, s_t)))
        for nstate, dc, move in nxt:
            nc = cost + dc
            if nc < dist.get(nstate, math.inf) - 1e-9:
                dist[nstate] = nc
                back[nstate] = (state, move)
                heapq.heappush(heap, (nc, tie, nstate))
                tie += 1
    if "goal" not in dist:
        return None
    moves = []
    st = "goal"
    while back[st] is not None:
        st, move = back[st]
        moves.append(move)
    return dist["goal"], moves[::-1]


def _sample_moves(town: TownMap, moves) -> tuple[np.ndarray, list, list]:
    """Raw samples (about 0.25 m apart) with their lane and command."""
    pts, lanes, cmds = [], [], []
    for mv in moves:
        if mv[0] == "lane":
            _, idx, s0, s1 = mv
            lane = town.lane(idx)
            n = max(1, int(math.ceil((s1 - s0) / 0.25)))
            for i in range(n + 1):
                pts.append(lane.position(s0 + (s1 - s0) * i / n, 0.0))
                lanes.append(idx)
                cmds.append(RoadOption.LANEFOLLOW)
        else:
            _, src, dst, s0, s_t = mv
            ls, lt = town.lane(src), town.lane(dst)
            cmd = (RoadOption.CHANGELANELEFT if dst == town.left_neighbour(src)
                   else RoadOption.CHANGELANERIGHT)
            n = int(math.ceil(LANE_CHANGE_LENGTH / 0.25))
            for i in range(n + 1):
                u = i / n
                w = u * u * (3 - 2 * u)
                pa = ls.position(s0 + LANE_CHANGE_LENGTH * u, 0.0)
                pb = lt.position(s_t - LANE_CHANGE_LENGTH * (1 - u), 0.0)
                pts.append((1 - w) * pa + w * pb)
                lanes.append(src if w < 0.5 else dst)
                cmds.append(cmd)
    return np.array(pts, dtype=float), lanes, cmds


def _junction_commands(town: TownMap, pts: np.ndarray, lanes: list, cmds: list) -> None:
    """Overwrite commands on junction stretches with the turn class, in place."""
    i, n = 0, len(lanes)
    while i < n:
        j_id = town.junction_of_lane(lanes[i])
        if j_id is None:
            i += 1
            continue
        k = i
        while k < n and town.junction_of_lane(lanes[k]) == j_id:
            k += 1
        lane_in, lane_out = town.lane(lanes[i]), town.lane(lanes[k - 1])
        h_in = lane_in.heading_at(lane_in.local_coordinates(pts[i])[0])
        h_out = lane_out.heading_at(lane_out.local_coordinates(pts[k - 1])[0])
        d = wrap_angle(h_out - h_in)
        opt = (RoadOption.STRAIGHT if abs(d) < TURN_THRESHOLD
               else RoadOption.LEFT if d > 0 else RoadOption.RIGHT)
        for m in range(i, k):
            cmds[m] = opt
        i = k


def plan_route(town: TownMap, keypoints) -> DenseRoute:
    """Shortest-in-metres dense route through ``keypoints`` ((K >= 2, 2) world m).

    Raises:
        ValueError: a keypoint is off the road network, or unreachable from the
            previous one (the message names the town and the keypoint).
    """
    kp = np.asarray(keypoints, dtype=float).reshape(-1, 2)
    if len(kp) < 2:
        raise ValueError(f"{town.name}: a route needs at least 2 keypoints, got {len(kp)}")
    readings = [_readings(town, p, k) for k, p in enumerate(kp)]
    # Viterbi over readings: best[k][r] = (cost, moves so far)
    best = {r: (0.0, []) for r in readings[0]}
    for k in range(1, len(kp)):
        nb: dict = {}
        for rb in readings[k]:
            for ra, (ca, ma) in best.items():
                leg = _leg(town, ra, rb)
                if leg is not None and (rb not in nb or ca + leg[0] < nb[rb][0]):
                    nb[rb] = (ca + leg[0], ma + leg[1])
        if not nb:
            x, y = kp[k]
            raise ValueError(f"{town.name}: keypoint {k} at ({x:.1f}, {y:.1f}) is unreachable "
                             f"from keypoint {k - 1} along the lane graph")
        best = nb
    _, moves = min(best.values(), key=lambda v: v[0])
    pts, lanes, cmds = _sample_moves(town, moves)
    exact = _moves_length(town, moves)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(pts, axis=0), axis=1) > 1e-9])
    pts = pts[keep]
    lanes = [ln for ln, k in zip(lanes, keep) if k]
    cmds = [c for c, k in zip(cmds, keep) if k]
    _junction_commands(town, pts, lanes, cmds)
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    s = np.arange(0.0, total, 1.0)
    if total - s[-1] > 1e-6:
        s = np.append(s, total)
    out = np.stack([np.interp(s, cum, pts[:, 0]), np.interp(s, cum, pts[:, 1])], axis=1)
    src = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(pts) - 1)
    grad = np.gradient(out, axis=0) if len(out) > 1 else np.zeros_like(out)
    yaw = np.arctan2(grad[:, 1], grad[:, 0])
    commands = np.array([int(cmds[i]) for i in src], dtype=np.int64)
    lane_idx = tuple(lanes[i] for i in src)
    return DenseRoute(out, yaw, commands, lane_idx, exact)


def _moves_length(town: TownMap, moves) -> float:
    """Arc length of a move list: exact along lanes, sampled over lane changes."""
    total = 0.0
    for mv in moves:
        if mv[0] == "lane":
            total += mv[3] - mv[2]
        else:
            pts, _, _ = _sample_moves(town, [mv])
            total += float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
    return total
