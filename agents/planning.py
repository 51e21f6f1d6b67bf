"""The privileged route planner shared by the expert and the rule-based agent.

Each tick it turns the privileged view (ego, actors, governing light or stop
sign, dense route) into a target speed and an aim point for the PID
controllers. The target speed is the smallest of:

* the cruise speed (the lane's speed limit, capped by the config);
* the curvature-limited speed over the look-ahead, reachable with the
  comfortable deceleration: ``min_d sqrt(a_lat/|kappa(d)| + 2 a d)``;
* one *stop constraint* per reason: "be at speed ``v_p`` after travelling at
  most ``d`` m" gives ``sqrt(v_p^2 + 2 a_comf max(d, 0))``. Reasons: a red (or
  stoppable yellow) light, a stop sign not yet served, an actor in the route
  corridor ahead (both agents), and, for the expert only, a predicted box
  overlap of the ego's rollout along the route with an actor's kinematic-bicycle
  forecast (:mod:`agents.forecast`).

Distances ``d`` are measured for the ego's box centre along the route.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from agents.detour import DetourPlanner
from agents.forecast import boxes, boxes_overlap, curvature_from_yaw_rate, forecast_bicycle
from agents.planner_config import EXPERT, RULE_BASED, PlannerConfig
from agents.rollout import speed_rollout
from agents.route_geometry import LateralOffset, RouteGeometry, RouteTracker, path_poses
from agents.scene import ActorHistory, HazardKind, Scene
from harness.world.layout import LightState, RoadOption
from harness.world.state import ActorClass

JUNCTION_COMMANDS = (int(RoadOption.LEFT), int(RoadOption.RIGHT), int(RoadOption.STRAIGHT))


class Reason(enum.Enum):
    """Why the target speed is what it is (the binding constraint)."""

    CRUISE = "cruise"
    CURVE = "curve"
    LIGHT = "light"
    STOP_SIGN = "stop_sign"
    OBSTACLE = "obstacle"  # an actor in the route corridor ahead
    PEDESTRIAN = "pedestrian"  # a pedestrian in the corridor ahead
    FORECAST = "forecast"  # predicted box overlap (expert)
    DETOUR = "detour"  # speed cap on a detour
    ROUTE_END = "route_end"


@dataclass(frozen=True)
class Plan:
    """One tick's plan.

    Attributes:
        target_speed: m/s (>= 0).
        aim: (2,) world aim point for the lateral controller, m.
        reason: the binding constraint.
        s: the ego's progress along the route, m.
        stop_distance: the binding stop constraint's ``d`` (inf if none), m.
        actor_id: the actor behind the binding constraint, or None.
    """

    target_speed: float
    aim: np.ndarray
    reason: Reason
    s: float
    stop_distance: float = math.inf
    actor_id: int | None = None


@dataclass
class _Constraints:
    speed: float = math.inf
    reason: Reason = Reason.CRUISE
    distance: float = math.inf
    actor: int | None = None

    def add_speed(self, v: float, reason: Reason) -> None:
        if v < self.speed:
            self.speed, self.reason, self.distance, self.actor = v, reason, math.inf, None

    def add_stop(self, d: float, v_p: float, decel: float, reason: Reason,
                 actor: int | None = None) -> None:
        v = math.sqrt(max(v_p, 0.0) ** 2 + 2.0 * decel * max(d, 0.0))
        if v < self.speed:
            self.speed, self.reason, self.distance, self.actor = v, reason, d, actor


class Planner:
    """Stateful per-route planner; call :meth:`reset` with the route first.

    Attributes:
        conflict: the first predicted overlap of the last tick, ``(actor id, time
            ahead s, ego distance m)``, binding or not; None if none (or no forecast).
    """

    def __init__(self, config: PlannerConfig = EXPERT) -> None:
        self.config = config
        self.geometry: RouteGeometry | None = None
        self.tracker: RouteTracker | None = None
        self.conflict: tuple[int, float, float] | None = None

    def reset(self, route) -> None:
        """Start a route (a DenseRoute-like object)."""
        self.geometry = RouteGeometry.from_dense(route)
        self.tracker = RouteTracker(self.geometry)
        self.history = ActorHistory()
        self.served_stops: set[int] = set()
        self._light_decision: tuple[int, bool] | None = None
        self._stopped_since: float | None = None
        self._forecast_block_since: float | None = None
        self._creep_until = -math.inf
        self.detour = DetourPlanner(self.config, self.geometry)
        self.offset: LateralOffset | None = None
        self._blocker: int | None = None
        self._from_behind: set[int] = set()

    # ------------------------------------------------------------------ main
    def plan(self, scene: Scene) -> Plan:
        """Plan one tick for ``scene``."""
        if self.geometry is None or self.tracker is None:
            raise RuntimeError("Planner.plan called before reset(route)")
        c, g, ego = self.config, self.geometry, scene.ego
        s_ego = self.tracker.update(np.array([ego.x, ego.y]))
        wide = self.history.update(scene, c.detour_scan_radius)
        near = wide.within(ego.x, ego.y, c.detection_radius)
        if self.offset is not None or self._blocked_by_static(wide):
            self.offset = self.detour.update(scene, s_ego, wide, self.offset)
        cons = _Constraints()
        v_free = self._free_speed(scene, s_ego, cons)
        self._hazard(scene, s_ego, cons)
        static_stop = cons.distance
        self._corridor(scene, s_ego, near, cons)
        if self.offset is not None:
            cons.add_speed(c.detour_speed, Reason.DETOUR)
        in_creep = scene.t < self._creep_until
        self.conflict = None
        if c.use_forecast and not in_creep:
            before = cons.speed
            v_plan = v_free if math.isfinite(static_stop) else min(v_free, cons.speed)
            self._forecast(scene, s_ego, near, v_plan, static_stop, cons)
            self._update_creep(scene, forecast_binding=cons.speed < before)
            if self._merging(s_ego) and self.conflict is not None and \
                    self.conflict[0] in self._from_behind:
                # A car coming up behind on the lane we pull into: give the pull-out
                # up (back to our lane, behind the obstacle) rather than brake in its way.
                self.offset = None
                self.detour.obstacle_ids = set()
        elif in_creep:
            cons.add_speed(c.creep_speed, cons.reason)
        remaining = g.length - s_ego
        cons.add_stop(remaining + 1.0, 0.0, c.comfort_decel, Reason.ROUTE_END)
        aim = self._aim(s_ego, ego.speed)
        self._blocker = cons.actor if cons.reason is Reason.OBSTACLE else None
        return Plan(float(max(cons.speed, 0.0)), aim, cons.reason, s_ego, cons.distance,
                    cons.actor)

    def _merging(self, s_ego: float) -> bool:
        """Whether the ego is pulling out onto a detour (less than half way over)."""
        off = self.offset
        return off is not None and s_ego < off.s1 and abs(float(off.at(s_ego))) < 0.5 * abs(
            off.offset)

    def _blocked_by_static(self, actors) -> bool:
        """Whether last tick's binding obstacle is a static one (worth a detour)."""
        if self._blocker is None:
            return False
        k = np.flatnonzero(actors.id == self._blocker)
        if not len(k):
            return False
        i = int(k[0])
        return bool(actors.cls[i] == ActorClass.PARKED
                    or (actors.still_for[i] >= self.config.detour_still_time
                        and actors.cls[i] != ActorClass.PEDESTRIAN))

    # ------------------------------------------------------------ pieces
    def _free_speed(self, scene: Scene, s_ego: float, cons: _Constraints) -> float:
        c, g = self.config, self.geometry
        limit = scene.speed_limit if scene.speed_limit else c.default_speed_limit
        cruise = min(limit, c.max_speed)
        cons.add_speed(cruise, Reason.CRUISE)
        d = np.arange(0.0, 40.0, 1.0)
        kappa = np.abs(g.value_at(g.curvature, s_ego + d))
        v_k = np.sqrt(c.lateral_accel / np.maximum(kappa, 1e-4))
        v_curve = float(np.min(np.sqrt(v_k**2 + 2.0 * c.comfort_decel * d)))
        cons.add_speed(v_curve, Reason.CURVE)
        return min(cruise, v_curve)

    def _hazard(self, scene: Scene, s_ego: float, cons: _Constraints) -> None:
        c, hz, ego = self.config, scene.hazard, scene.ego
        if hz is None or hz.distance < -0.5:
            self._light_decision = None
            return
        d_front = hz.distance  # front bumper to the stop line
        v = ego.speed
        if hz.kind is HazardKind.TRAFFIC_LIGHT:
            if hz.state not in (LightState.RED, LightState.YELLOW):
                self._light_decision = None
                return
            # Decide once per light and phase, then keep to it: a stop once begun
            # is finished, and a yellow run through is not aborted.
            if self._light_decision is None or self._light_decision[0] != hz.id:
                decel = c.hard_decel if hz.state == LightState.RED else c.comfort_decel
                stop = d_front - c.line_margin >= v * v / (2.0 * decel) - 0.5
                self._light_decision = (hz.id, stop)
            if self._light_decision[1]:
                cons.add_stop(d_front - c.line_margin, 0.0, c.comfort_decel, Reason.LIGHT)
            return
        if hz.kind is HazardKind.STOP_SIGN and hz.id not in self.served_stops:
            if ego.speed < 0.1 and d_front <= c.stop_area:
                if self._stopped_since is None:
                    self._stopped_since = scene.t
                if scene.t - self._stopped_since >= c.stop_wait:
                    self.served_stops.add(hz.id)
                    self._stopped_since = None
                    return
            else:
                self._stopped_since = None
            cons.add_stop(d_front - c.line_margin, 0.0, c.comfort_decel, Reason.STOP_SIGN)

    def _corridor(self, scene: Scene, s_ego: float, actors, cons: _Constraints) -> None:
        """Actors overlapping the ego box swept along the path ahead (now)."""
        c, ego = self.config, scene.ego
        if len(actors) == 0:
            return
        v = ego.speed
        look = max(c.corridor_min, v * c.corridor_time + v * v / (2 * c.comfort_decel))
        look += c.follow_gap + c.follow_headway * v
        reach = look + ego.length + 4.0
        close = np.hypot(actors.x - ego.x, actors.y - ego.y) <= reach
        if not close.any():
            return
        actors = actors.take(np.flatnonzero(close))
        step = 1.0
        ds = np.arange(step, look + step, step)  # front-bumper distances ahead
        px, py, pyaw = path_poses(self.geometry, s_ego + 0.5 * ego.length + ds - 0.5 * step,
                                  self.offset)
        sweep = boxes(px, py, pyaw, step * 1.05, ego.width + 2 * c.corridor_margin)  # (K,5)
        hit = boxes_overlap(sweep[None, :, :], actors.boxes()[:, None, :])  # (N, K)
        rows = np.nonzero(hit.any(axis=1))[0]
        for i in rows:
            k = int(np.argmax(hit[i]))
            if not c.corridor_crossers and actors.speed[i] > 1.0 and actors.cls[i] != \
                    ActorClass.PEDESTRIAN and abs(math.cos(actors.yaw[i] - pyaw[k])) < 0.5:
                continue  # a vehicle crossing the path: the forecast decides
            free = float(ds[k] - step)  # bumper distance to the actor's box
            if actors.cls[i] == ActorClass.PEDESTRIAN:
                cons.add_stop(free - c.pedestrian_gap, 0.0, c.comfort_decel, Reason.PEDESTRIAN,
                              int(actors.id[i]))
                continue
            along = math.cos(actors.yaw[i] - float(pyaw[k]))
            v_p = max(0.0, actors.speed[i] * along)
            gap = c.follow_gap + c.follow_headway * min(v, v_p + 2.0)
            if actors.cls[i] == ActorClass.PARKED or actors.still_for[i] > 1.0:
                gap = c.static_gap
            cons.add_stop(free - gap, v_p, c.comfort_decel, Reason.OBSTACLE, int(actors.id[i]))

    def _forecast(self, scene: Scene, s_ego: float, actors, v_plan: float,
                  static_stop: float, cons: _Constraints) -> None:
        """Brake on predicted overlap of the ego rollout with actor forecasts."""
        c, ego, g = self.config, scene.ego, self.geometry
        if len(actors) == 0:
            return
        # Skip actors behind the ego moving our way (they would hit us; braking
        # does not help) and static ones (the corridor handles them).
        cy, sy = math.cos(ego.yaw), math.sin(ego.yaw)
        rel_x = (actors.x - ego.x) * cy + (actors.y - ego.y) * sy
        same_dir = np.cos(actors.yaw - ego.yaw) > 0.5
        behind = (rel_x < -0.5 * ego.length) & same_dir
        self._from_behind = set(int(i) for i in actors.id[behind])
        keep = (actors.cls != ActorClass.PARKED)
        if not self._merging(s_ego):
            keep &= ~behind
        keep &= ~((actors.speed < 0.05) & (actors.cls != ActorClass.PEDESTRIAN))
        # Only actors that can reach the ego's rollout within the horizon.
        horizon_max = max(c.horizon_junction, c.horizon_road)
        reach = (actors.speed * horizon_max + max(v_plan, ego.speed) * horizon_max
                 + ego.length + 6.0)
        keep &= np.hypot(actors.x - ego.x, actors.y - ego.y) <= reach
        idx = np.nonzero(keep)[0]
        if idx.size == 0:
            return
        ahead = g.commands[(g.s >= s_ego) & (g.s <= s_ego + c.junction_lookahead)]
        junction = bool(np.isin(ahead, JUNCTION_COMMANDS).any())
        horizon = c.horizon_junction if junction else c.horizon_road
        steps = max(1, int(round(horizon / c.forecast_dt)))
        # Ego rollout along the (offset) path: accelerate to v_plan, never past
        # a static stop point (light / stop sign).
        s_roll = speed_rollout(ego.speed, v_plan, c.accel, c.comfort_decel,
                               c.forecast_dt, steps)
        s_roll = np.minimum(s_roll, max(static_stop, 0.0))
        ex, ey, eyaw = path_poses(g, s_ego + s_roll, self.offset)
        fwd = 0.5 * c.forecast_length_margin
        ego_boxes = boxes(ex + fwd * np.cos(eyaw), ey + fwd * np.sin(eyaw), eyaw,
                          ego.length + c.forecast_length_margin,
                          ego.width + 2 * c.forecast_margin)  # (T, 5)
        a = actors.take(idx)
        kappa = curvature_from_yaw_rate(a.speed, a.yaw_rate)
        kappa = np.where(a.cls == ActorClass.PEDESTRIAN, 0.0, kappa)
        f = forecast_bicycle(a.x, a.y, a.yaw, a.speed, kappa, a.accel, c.forecast_dt, steps)
        fb = boxes(f.x, f.y, f.yaw, a.length[:, None], a.width[:, None])  # (N, T, 5)
        hit = boxes_overlap(ego_boxes[None], fb)  # (N, T)
        # Current overlap (t = 0) counts as a conflict at the first step.
        hit[:, 0] |= boxes_overlap(ego_boxes[None, 0], a.boxes())
        if not hit.any():
            return
        k = int(np.argmax(hit.any(axis=0)))  # first conflicting step
        who = int(a.id[int(np.argmax(hit[:, k]))])
        self.conflict = (who, float(k + 1) * c.forecast_dt, float(s_roll[k]))
        for i in np.flatnonzero(hit.any(axis=1)):
            ki = int(np.argmax(hit[i]))
            d = self._conflict_distance(scene, s_ego, a, i, fb[i], float(s_roll[ki]))
            if ego.speed < c.start_gate_speed and d < c.start_gate_distance:
                d = 0.0  # do not set off towards a conflict close ahead
            cons.add_stop(d, 0.0, c.comfort_decel, Reason.FORECAST, int(a.id[i]))

    def _conflict_distance(self, scene: Scene, s_ego: float, a, i: int, future: np.ndarray,
                           s_conflict: float) -> float:
        """How far the ego centre may still go for a predicted conflict with actor
        ``i`` of ``a`` (forecast boxes ``future``, (T, 5)), m.

        An actor moving along the path (a leader) ends the rollout at the conflict
        point ``s_conflict`` less a margin. One that crosses the path (a pedestrian
        stepping out, a car from the side) must not find the ego *in its way*: the
        ego front stops a gap before the first place where the actor's predicted
        boxes meet the ego's corridor ahead.
        """
        c, ego = self.config, scene.ego
        px, py, pyaw = path_poses(self.geometry, np.array([s_ego + s_conflict]), self.offset)
        along = math.cos(float(a.yaw[i]) - float(pyaw[0]))
        if along > 0.7 and a.cls[i] != ActorClass.PEDESTRIAN:
            return s_conflict - c.conflict_margin
        step = 1.0
        ds = np.arange(-0.5 * ego.length + step, s_conflict + 0.5 * ego.length + step, step)
        px, py, pyaw = path_poses(self.geometry, s_ego + 0.5 * ego.length + ds - 0.5 * step,
                                  self.offset)
        sweep = boxes(px, py, pyaw, step * 1.05, ego.width + 2 * c.corridor_margin)  # (K, 5)
        met = boxes_overlap(sweep[None, :, :], future[:, None, :]).any(axis=0)  # (K,)
        if not met.any():
            return s_conflict - c.conflict_margin
        free = float(ds[int(np.argmax(met))] - step)  # front-bumper distance to its path
        gap = c.pedestrian_gap if a.cls[i] == ActorClass.PEDESTRIAN else c.conflict_margin
        return free - gap

    def _update_creep(self, scene: Scene, forecast_binding: bool) -> None:
        c = self.config
        stopped = scene.ego.speed < 0.1
        if forecast_binding and stopped:
            if self._forecast_block_since is None:
                self._forecast_block_since = scene.t
            elif scene.t - self._forecast_block_since > c.creep_after:
                self._creep_until = scene.t + c.creep_time
                self._forecast_block_since = None
        else:
            self._forecast_block_since = None

    def _aim(self, s_ego: float, speed: float) -> np.ndarray:
        c = self.config
        look = min(max(c.aim_base + c.aim_gain * speed, c.aim_base), c.aim_max)
        x, y, _ = path_poses(self.geometry, np.array([s_ego + look]), self.offset)
        return np.array([float(x[0]), float(y[0])])


__all__ = ["EXPERT", "RULE_BASED", "Plan", "Planner", "PlannerConfig", "Reason",
           "speed_rollout"]
