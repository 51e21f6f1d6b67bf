"""Local detours around static obstacles in the ego's lane (lane_obstacle).

When the route corridor ahead is blocked by a static obstacle (a parked or
broken-down car, or an actor that has not moved for ``detour_still_time`` s and
is not queued behind another vehicle) away from junctions and signals, the
planner shifts its path sideways by one lane width onto the neighbouring lane:
first a same-direction lane, else the opposite-direction lane. A side is taken
only if the map says the shifted path is on a driving lane for its whole length
and it is free: no standing actor on the shifted path, and for the forecasting
expert no moving actor (constant velocity) within a ``detour_time_gap`` of the
ego's own rollout along the detour at any time until it is back. The rule-based
agent looks at current positions only and wants the whole stretch clear (the
target lane from ``detour_free_behind`` m behind the ego to
``detour_free_opposite`` m beyond the detour on an opposite lane, and the ego's
own lane behind).
"""

from __future__ import annotations

import math

import numpy as np

from agents.forecast import boxes, boxes_overlap
from agents.rollout import speed_rollout
from agents.route_geometry import LateralOffset, RouteGeometry, path_poses
from harness.world.layout import RoadOption
from harness.world.state import ActorClass

_FREE_COMMANDS = (int(RoadOption.LANEFOLLOW), int(RoadOption.VOID))


def queued(actors, idx: np.ndarray, gap: float) -> np.ndarray:
    """(K,) bool: whether each still vehicle ``actors[idx]`` waits in a queue: another
    vehicle (moving class: not parked, not a pedestrian) is ahead of it in its lane and
    direction, with at most ``gap`` m between the bumpers. Parked cars are never queued."""
    movers = np.flatnonzero((actors.cls != ActorClass.PARKED)
                            & (actors.cls != ActorClass.PEDESTRIAN))
    if movers.size < 2:
        return np.zeros(idx.size, bool)
    c, s = np.cos(actors.yaw[idx])[:, None], np.sin(actors.yaw[idx])[:, None]  # (K, 1)
    dx = actors.x[movers][None] - actors.x[idx][:, None]  # (K, M)
    dy = actors.y[movers][None] - actors.y[idx][:, None]
    ahead = c * dx + s * dy  # along each candidate's heading, m
    side = -s * dx + c * dy
    bumpers = ahead - 0.5 * (actors.length[idx][:, None] + actors.length[movers][None])
    same_way = np.cos(actors.yaw[movers][None] - actors.yaw[idx][:, None]) > 0.7
    close = (ahead > 0.0) & (bumpers <= gap) & (np.abs(side) < 1.5) & same_way  # not itself
    return close.any(axis=1) & (actors.cls[idx] != ActorClass.PARKED)


class DetourPlanner:
    """Decides and keeps a :class:`LateralOffset` around a static obstacle.

    Settings come from the planner config (``detour_*`` fields and the
    corridor margin); see :class:`agents.planning.PlannerConfig`.
    """

    def __init__(self, config, geometry: RouteGeometry) -> None:
        self.config = config
        self.geometry = geometry
        self.obstacle_ids: set[int] = set()

    def passing(self, actor_id: int) -> bool:
        """Whether ``actor_id`` is an obstacle the current detour goes around."""
        return int(actor_id) in self.obstacle_ids

    def update(self, scene, s_ego: float, actors, current: LateralOffset | None
               ) -> LateralOffset | None:
        """Return the detour to follow this tick (``current`` kept until passed)."""
        c = self.config
        if current is not None:
            if s_ego < current.s1 and self._obstacle_drove_off(actors):
                self.obstacle_ids = set()  # not an obstacle after all: back into the lane
                return None
            if s_ego < current.s3:
                return current
            self.obstacle_ids = set()
        if not c.detour or scene.town_map is None or len(actors) == 0:
            return None
        blocked = self._static_blockers(scene, s_ego, actors)
        if blocked is None:
            return None
        ids, s_rear, s_front = blocked
        lane_w = self._lane_width(scene)
        candidates = []
        for side in (1.0, -1.0):
            kind = self._lane_kind(scene, s_rear, s_front, side * lane_w)
            if kind is not None:
                candidates.append((0 if kind == "same" else 1, side, kind))
        for _, side, kind in sorted(candidates):
            off = self._offset(scene, s_ego, s_rear, s_front, side * lane_w)
            if off is not None and self._free(scene, s_ego, actors, ids, off, kind):
                self.obstacle_ids = set(int(i) for i in ids)
                return off
        return None

    # ------------------------------------------------------------------ parts
    def _obstacle_drove_off(self, actors) -> bool:
        """Whether a vehicle the detour goes around is moving again (>= 0.5 m/s)."""
        k = np.isin(actors.id, list(self.obstacle_ids))
        return bool((k & (actors.speed >= 0.5) & (actors.cls != ActorClass.PARKED)).any())

    def _static_blockers(self, scene, s_ego: float, actors):
        """Static actors overlapping the corridor within ``detour_range`` ahead:
        their ids and the ``s`` range they cover, or None."""
        c, g, ego = self.config, self.geometry, scene.ego
        static = (actors.cls == ActorClass.PARKED) | (
            (actors.still_for >= c.detour_still_time) & (actors.cls != ActorClass.PEDESTRIAN))
        static &= np.hypot(actors.x - ego.x, actors.y - ego.y) <= c.detour_range + ego.length + 8
        idx = np.nonzero(static)[0]
        idx = idx[~queued(actors, idx, c.detour_queue_gap)]
        if idx.size == 0:
            return None
        lo = int(np.searchsorted(g.s, s_ego)) - 1
        hi = int(np.searchsorted(g.s, s_ego + c.detour_range + 10.0)) + 1
        s_a, lat, _ = g.project(np.stack([actors.x[idx], actors.y[idx]], -1), lo, hi)
        rel_yaw = actors.yaw[idx] - g.value_at(g.yaw, s_a)
        half_lat = 0.5 * (actors.length[idx] * np.abs(np.sin(rel_yaw))
                          + actors.width[idx] * np.abs(np.cos(rel_yaw)))
        half_lon = 0.5 * (actors.length[idx] * np.abs(np.cos(rel_yaw))
                          + actors.width[idx] * np.abs(np.sin(rel_yaw)))
        in_lane = np.abs(lat) - half_lat < 0.5 * ego.width + c.corridor_margin
        ahead = (s_a - half_lon > s_ego + 0.5 * ego.length) & (
            s_a - half_lon < s_ego + 0.5 * ego.length + c.detour_range)
        hit = np.nonzero(in_lane & ahead)[0]
        if hit.size == 0:
            return None
        first = hit[np.argmin(s_a[hit])]
        s_rear = float(s_a[first] - half_lon[first])
        # Cluster obstacles within 15 m of each other (cones, a crash scene).
        order = hit[np.argsort(s_a[hit])]
        s_front = s_rear
        ids = []
        for j in order:
            if s_a[j] - half_lon[j] > s_front + 15.0:
                break
            s_front = max(s_front, float(s_a[j] + half_lon[j]))
            ids.append(int(actors.id[idx[j]]))
        # Not near junctions or signals: a queue there is traffic, not an obstacle.
        near = (g.s >= s_rear - 15.0) & (g.s <= s_front + 10.0)
        if not np.isin(g.commands[near], _FREE_COMMANDS).all():
            return None
        hz = scene.hazard
        if hz is not None and hz.distance < (s_front - s_ego) + 15.0:
            return None
        return np.array(ids), s_rear, s_front

    def _lane_width(self, scene) -> float:
        q = scene.town_map.lane_at((scene.ego.x, scene.ego.y), scene.ego.yaw)
        return float(q.width) if q is not None else 3.5

    def _lane_kind(self, scene, s_rear: float, s_front: float, offset: float) -> str | None:
        """'same' / 'opposite' if the shifted stretch lies on driving lanes."""
        g, m = self.geometry, scene.town_map
        s = np.arange(s_rear - 12.0, s_front + 12.0, 2.0)
        x, y, yaw = g.pose_at(s)
        x, y = x - offset * np.sin(yaw), y + offset * np.cos(yaw)
        kinds = set()
        for xi, yi, yi_yaw in zip(x, y, yaw, strict=True):
            q = m.lane_at((float(xi), float(yi)))
            if q is None or abs(q.lateral) > 0.35 * q.width:
                return None
            kinds.add("same" if math.cos(q.heading - yi_yaw) > 0 else "opposite")
        return "opposite" if "opposite" in kinds else "same"

    def _offset(self, scene, s_ego, s_rear, s_front, offset) -> LateralOffset | None:
        c, ego = self.config, scene.ego
        ramp = min(max(c.detour_ramp_gain * ego.speed + 6.0, 8.0), c.detour_ramp_max)
        # The shift must be ~90 % done (smoothstep 0.8 of the ramp) when the
        # ego's front reaches the obstacle's rear.
        s_reach = s_rear - 0.5 * ego.length - 0.5
        s0 = max(s_ego + 0.2, s_reach - 0.8 * ramp)
        ramp = (s_reach - s0) / 0.8
        if ramp < c.detour_ramp_min:
            return None
        s1 = s0 + ramp
        s2 = max(s1, s_front + 0.5 * ego.length + 1.5)
        return LateralOffset(s0, s1, s2, s2 + ramp, offset)

    def _free(self, scene, s_ego, actors, obstacle_ids, off: LateralOffset, kind: str) -> bool:
        """No other actor in the shifted corridor (now, or forecast at constant
        velocity until the ego is back, for the expert)."""
        c, g, ego = self.config, self.geometry, scene.ego
        others = np.nonzero(~np.isin(actors.id, obstacle_ids))[0]
        if others.size == 0:
            return True
        # The path itself, plus the full-offset lane behind (traffic coming up
        # on a same-direction lane) and beyond (oncoming traffic).
        back = c.detour_free_behind if kind == "same" else 5.0
        extra = c.detour_free_opposite if kind == "opposite" else 5.0
        s_path = np.arange(off.s0, off.s3, 1.0)
        s_lane = np.concatenate([np.arange(s_ego - back, off.s0, 1.0),
                                 np.arange(off.s3, off.s3 + extra, 1.0)])
        x, y, yaw = path_poses(g, s_path, off)
        xl, yl, yawl = g.pose_at(s_lane)
        xl, yl = xl - off.offset * np.sin(yawl), yl + off.offset * np.cos(yawl)
        # Our own lane behind too: a car there may pull out as we do.
        s_own = np.arange(s_ego - back, s_ego - 0.5 * ego.length - 1.0, 1.0)
        xo, yo, yawo = g.pose_at(s_own)
        sweep = boxes(np.concatenate([x, xl, xo]), np.concatenate([y, yl, yo]),
                      np.concatenate([yaw, yawl, yawo]), 1.2,
                      ego.width + 2 * c.corridor_margin)  # (K, 5)
        a = actors.take(others)
        n_path = len(s_path)
        # Standing actors matter only on the path itself (plus 5 m); moving ones
        # also on the lane behind / beyond it, and along their forecast (expert).
        moving = a.speed >= 0.5
        still = ~moving
        if still.any():
            end = path_poses(g, np.arange(off.s3, off.s3 + 5.0, 1.0), off)
            tip = boxes(*end, 1.2, ego.width + 2 * c.corridor_margin)
            path_sweep = np.concatenate([sweep[:n_path], tip])
            sb = boxes(a.x[still], a.y[still], a.yaw[still], a.length[still], a.width[still])
            if boxes_overlap(sb[:, None, :], path_sweep[None]).any():
                return False
        if not moving.any():
            return True
        a = a.take(np.flatnonzero(moving))
        if not c.use_forecast:  # rule-based: the whole stretch must be clear now
            fb = boxes(a.x, a.y, a.yaw, a.length, a.width)  # (N, 5)
            return not bool(boxes_overlap(fb[:, None, :], sweep[None]).any())
        # Expert: where the ego will be on its detour (accelerating to the detour
        # speed) against where each moving actor will be (constant velocity), with a
        # time gap ahead of the actor, at the same times.
        t_pass = (off.s3 - s_ego) / max(c.detour_speed, 1.0) + 2.0
        steps = 16
        dt = t_pass / steps
        times = dt * np.arange(0, steps + 1)
        s_roll = np.concatenate([[0.0], speed_rollout(ego.speed, c.detour_speed, c.accel,
                                                      c.comfort_decel, dt, steps)])
        ex, ey, eyaw = path_poses(g, s_ego + s_roll, off)
        eb = boxes(ex, ey, eyaw, ego.length + 2.0, ego.width + 2 * c.corridor_margin)  # (T, 5)
        lead = c.detour_time_gap * a.speed  # m of free road kept ahead of each actor
        cx, cy = np.cos(a.yaw), np.sin(a.yaw)
        px = a.x[:, None] + (a.speed * cx)[:, None] * times[None] + (0.5 * lead * cx)[:, None]
        py = a.y[:, None] + (a.speed * cy)[:, None] * times[None] + (0.5 * lead * cy)[:, None]
        fb = boxes(px, py, a.yaw[:, None], (a.length + lead)[:, None], a.width[:, None])
        return not bool(boxes_overlap(eb[None], fb).any())  # (N, T)
