"""Background vehicles: highway-env IDM/MOBIL vehicles with the measured bugs fixed.

:class:`BackgroundVehicle` subclasses highway-env's ``IDMVehicle`` and fixes, in our code
(``docs``: ``shared/spec/highway-env.md``):

1. speed never goes below 0 (stock IDM reverses when the gap is short);
2. the gap to the leader is measured along the lane graph, across connected segments
   (stock IDM projects the leader on the follower's current lane);
3. crashed vehicles stop and are removed by the traffic manager;
4. junctions are entered only with a reservation (:mod:`harness.world.junctions`).

Parameters live on each instance (``self.params`` and the instance attributes
``DISTANCE_WANTED`` etc. that shadow, never overwrite, highway-env's class attributes).

Rules: stop at the stop line on red, and on yellow when the stop needs at most ``yellow_max_decel``;
full stop at a stop sign, then first come first served, as at unsignalised junctions; stop before
a crosswalk a pedestrian occupies; slow down for curves. Routes are random walks on the lane graph
(IDM and the MOBIL lane choice: :mod:`harness.world.mobil`).
"""

from __future__ import annotations

import math

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle

from harness.world.config import DriverParams
from harness.world.junctions import LaneGraph, LaneInfo, Request, StopKind, curve_speed
from harness.world.layout import LaneIndex, LightState
from harness.world.mobil import choose_lane, idm_accel
from harness.world.occupancy import Occupant, TickContext

_INF = math.inf


class BackgroundVehicle(IDMVehicle):
    """A background car on a random route through the lane graph.

    Args:
        road: the highway-env Road (network lookups only).
        vid: actor id. route: lanes to follow, starting with the current one.
        s: centre's longitudinal coordinate on ``route[0]``, m. speed: m/s.
        params: this driver's parameters. rng: this vehicle's random generator.
        length, width: body, m.
        obey_rules: False for scripted rule breakers (they ignore lights and junctions).
        scripted: a scenario's car (the traffic manager never despawns it).
    """

    def __init__(self, road, vid: int, route: list[LaneIndex], s: float, speed: float,
                 params: DriverParams, rng: np.random.Generator, graph: LaneGraph,
                 length: float = 4.8, width: float = 2.0, obey_rules: bool = True,
                 scripted: bool = False) -> None:
        lane = graph.info(route[0]).lane
        pos, heading = lane.position(s, 0.0), float(lane.heading_at(s))
        super().__init__(None, pos, heading, speed, target_lane_index=route[0],
                         target_speed=0.0, route=None, enable_lane_change=True, timer=0.0)
        self.road = road
        self.id = vid
        self.params = params
        self.rng = rng
        self.graph = graph
        self.obey_rules = obey_rules
        self.scripted = scripted
        self.LENGTH, self.WIDTH = float(length), float(width)
        self.diagonal = math.hypot(self.LENGTH, self.WIDTH)
        # IDM/MOBIL parameters as instance attributes (shadowing highway-env's class ones).
        self.COMFORT_ACC_MAX = params.comfort_acc_max
        self.COMFORT_ACC_MIN = -params.comfort_decel
        self.DISTANCE_WANTED = params.jam_distance
        self.TIME_WANTED = params.time_headway
        self.DELTA = params.delta
        self.POLITENESS = params.politeness
        self.LANE_CHANGE_MIN_ACC_GAIN = params.lane_change_min_gain
        self.LANE_CHANGE_MAX_BRAKING_IMPOSED = params.lane_change_max_braking
        self.LANE_CHANGE_DELAY = params.lane_change_delay
        self.route_lanes: list[LaneIndex] = list(route)
        self.route_pos = 0
        self.lane_index, self.lane = route[0], lane
        self.s, self.lat = float(s), 0.0
        self.changing_from: LaneIndex | None = None
        self.speed_override: float | None = None
        self.crash_t: float | None = None
        self.ran_red_t: float | None = None
        self.odometer = 0.0
        self._stopped_sign: int | None = None
        self._stop_time = 0.0
        self._stop_done_t = 0.0
        self._arrive: tuple[LaneIndex, float] | None = None
        self._last_line: tuple[int, float] | None = None
        self._pending: tuple[LaneIndex, float] | None = None
        self._fixed_stop = _INF
        self._leader: tuple[float, float] = (_INF, 0.0)
        self._a_curve = _INF
        self._dt = 0.05
        self._extend_route()

    # ----------------------------------------------------------------- route
    def _extend_route(self) -> None:
        while (len(self.route_lanes) - self.route_pos < 5
               or self.graph.junction_of(self.route_lanes[-1]) is not None):
            last = self.route_lanes[-1]
            succ = self.graph.info(last).successors
            if not succ:
                return
            j = self.graph.junction_of(last)
            if j is not None:  # never loop inside a junction (a roundabout ring)
                seen = {n for li in self.route_lanes[-16:] for n in li[:2]}
                succ = tuple(c for c in succ if c[1] not in seen) or succ
            self.route_lanes.append(succ[int(self.rng.integers(len(succ)))])
        if self.route_pos > 8:
            del self.route_lanes[: self.route_pos - 1]
            self.route_pos = 1

    def on_state_update(self) -> None:
        """Advance along the route (replaces highway-env's linear closest-lane search)."""
        lane = self.graph.info(self.route_lanes[self.route_pos]).lane
        s, lat = lane.local_coordinates(self.position)
        while s > lane.length and self.route_pos + 1 < len(self.route_lanes):
            self.route_pos += 1
            lane = self.graph.info(self.route_lanes[self.route_pos]).lane
            s, lat = lane.local_coordinates(self.position)
            self.changing_from = None
        self.lane_index = self.target_lane_index = self.route_lanes[self.route_pos]
        self.lane = lane
        self.s, self.lat = float(s), float(lat)
        if self.changing_from is not None and abs(self.lat) < 0.5:
            self.changing_from = None
        self._extend_route()

    def route_heading(self, ds: float) -> float:
        """Lane heading ``ds`` m ahead of the centre along the route, rad."""
        s, k = self.s + ds, self.route_pos
        info = self.graph.info(self.route_lanes[k])
        while s > info.length and k + 1 < len(self.route_lanes):
            s -= info.length
            k += 1
            info = self.graph.info(self.route_lanes[k])
        return float(info.lane.heading_at(min(s, info.length)))

    # -------------------------------------------------------------- planning
    def desired_speed(self, info: LaneInfo) -> float:
        """Desired speed on the current lane, m/s."""
        if self.speed_override is not None:
            return self.speed_override
        v0 = self.params.speed_factor * info.speed_limit
        return min(v0, curve_speed(info.curvature, self.params.lateral_acc_max))

    def plan(self, ctx: TickContext) -> None:
        """Phase 1 of a tick: look ahead along the route, queue a junction request."""
        p = self.params
        half = 0.5 * self.LENGTH
        v = self.speed
        info = self.graph.info(self.lane_index)
        held = ctx.junctions.holder_of(self.id)
        if info.junction_id is not None:
            ctx.junctions.occupy(self.id, self.path_from(self.route_pos))
            self._stopped_sign = None
        elif held is not None and self.s - half > 0.5 and held != self._next_path():
            ctx.junctions.release(self.id)
        self._dt, self._pending = ctx.dt, None
        self._fixed_stop = self._a_curve = _INF
        self._leader = (_INF, 0.0)
        if self.obey_rules and self.crash_t is None:
            self._consider_lane_change(ctx, info)
        lookahead = max(40.0, v * v / (2.0 * p.comfort_decel) + v * p.time_headway + 25.0)
        start = -self.s
        k = self.route_pos
        first_junction = True
        while k < len(self.route_lanes):
            li = self.route_lanes[k]
            li_info = self.graph.info(li)
            occ = ctx.occupancy.first_ahead(li, self.s if k == self.route_pos else -_INF,
                                            self.id)
            lead_gap = _INF
            if occ is not None:
                lead_gap = start + occ.s - occ.half_length - half
                if lead_gap < self._leader[0]:
                    self._leader = (lead_gap, occ.speed)
            if k > self.route_pos and li_info.curvature > 1e-3:
                vc = min(curve_speed(li_info.curvature, p.lateral_acc_max),
                         li_info.speed_limit)
                d = max(start - half, 0.5)
                if v > vc:
                    self._a_curve = min(self._a_curve, (vc * vc - v * v) / (2.0 * d))
            if self.obey_rules:
                for cw, s0, _s1 in li_info.crosswalks:
                    d = start + s0 - half
                    if cw in ctx.occupied_crosswalks and d > -0.5:
                        self._fixed_stop = min(self._fixed_stop, d)
            nxt = self.route_lanes[k + 1] if k + 1 < len(self.route_lanes) else None
            if nxt is None and not li_info.successors:
                self._fixed_stop = min(self._fixed_stop, start + li_info.length - half)
            if (nxt is not None and li_info.junction_id is None
                    and self.graph.junction_of(nxt) is not None):
                d_line = start + li_info.entry_s - half
                if first_junction and lead_gap >= d_line:
                    self._junction_entry(ctx, li_info, nxt, k, d_line)
                elif self.obey_rules and d_line > -0.5:
                    self._fixed_stop = min(self._fixed_stop, d_line)
                first_junction = False
            if nxt is not None and lead_gap == _INF:
                self._merge_leader(ctx, li, nxt, start + li_info.length, half)
            if lead_gap < _INF:
                break
            start += li_info.length
            if start > lookahead:
                break
            k += 1

    def _merge_leader(self, ctx: TickContext, li: LaneIndex, nxt: LaneIndex, d_me: float,
                      half: float) -> None:
        """Zipper order at a merge: a car on another lane into ``nxt`` that is nearer the
        merge point (centre distance ``d_me`` for us) is a leader at the difference."""
        preds = self.graph.info(nxt).predecessors
        if len(preds) < 2:
            return
        for pred in preds:
            if pred == li:
                continue
            o = ctx.occupancy.last_behind(pred, _INF, self.id)
            if o is None:
                continue
            d_o = self.graph.info(pred).length - o.s
            if d_o < 0.0 or (d_o, o.id) > (d_me, self.id):
                continue
            merges = getattr(o.obj, "route_merges", None)  # the ego's route, in world v2
            if (isinstance(o.obj, BackgroundVehicle) and o.obj.next_lane() != nxt) or (
                    merges is not None and (pred, nxt) not in merges):
                continue
            gap = d_me - d_o - o.half_length - half
            if gap < self._leader[0]:
                self._leader = (gap, o.speed)

    def next_lane(self) -> LaneIndex | None:
        """The lane after the current one on the route."""
        k = self.route_pos + 1
        return self.route_lanes[k] if k < len(self.route_lanes) else None

    def path_from(self, k: int) -> tuple[LaneIndex, ...]:
        """The consecutive lanes of one junction on the route from index ``k``."""
        j = self.graph.junction_of(self.route_lanes[k])
        out = []
        while k < len(self.route_lanes) and j is not None and \
                self.graph.junction_of(self.route_lanes[k]) == j:
            out.append(self.route_lanes[k])
            k += 1
        return tuple(out)

    def _next_path(self) -> tuple[LaneIndex, ...] | None:
        for k in range(self.route_pos, min(self.route_pos + 3, len(self.route_lanes))):
            if self.graph.junction_of(self.route_lanes[k]) is not None:
                return self.path_from(k)
        return None

    def _junction_entry(self, ctx: TickContext, info: LaneInfo, conn: LaneIndex, k: int,
                        d_line: float) -> None:
        """Rules at the first junction ahead (``d_line``: front bumper to the line, m)."""
        p, v, rule = self.params, self.speed, info.stop
        path = self.path_from(k + 1)
        if rule is not None and rule.kind is StopKind.LIGHT:
            state = ctx.light_state(rule.control_id)
            last = self._last_line
            if last is not None and last[0] == rule.control_id and last[1] > 0 >= d_line:
                if state is LightState.RED:
                    self.ran_red_t = ctx.t
            self._last_line = (rule.control_id, d_line)
        if not self.obey_rules:
            return
        held = ctx.junctions.holder_of(self.id) == path
        must_stop = False
        priority_t = ctx.t
        if rule is not None and rule.kind is StopKind.LIGHT and d_line > -0.5:
            state = ctx.light_state(rule.control_id)
            need = v * v / (2.0 * d_line) if d_line > 0 else (0.0 if v < 0.5 else _INF)
            if state is LightState.RED:
                must_stop = need <= p.max_decel  # else it is past stopping: clear the box
            elif state is LightState.YELLOW:
                must_stop = need <= p.yellow_max_decel
        elif rule is not None and rule.kind is StopKind.STOP_SIGN:
            if self._stopped_sign != rule.control_id:
                must_stop = True
                if v < 0.1 and d_line <= rule.area_length:
                    self._stop_time += ctx.dt
                    if self._stop_time >= p.stop_sign_wait:
                        self._stopped_sign, self._stop_done_t = rule.control_id, ctx.t
                        must_stop = False
                else:
                    self._stop_time = 0.0
            priority_t = self._stop_done_t
        if must_stop:
            if held and d_line > 0:
                ctx.junctions.release(self.id)
            self._fixed_stop = min(self._fixed_stop, d_line)
            return
        if held:
            return
        if rule is None or rule.kind is StopKind.LIGHT:
            if self._arrive is None or self._arrive[0] != conn:
                self._arrive = (conn, ctx.t)
            priority_t = self._arrive[1]
        if d_line <= max(8.0, 4.0 * v):
            ctx.junctions.request(Request(self.id, path, (priority_t, self.id),
                                          self._exit_ok(ctx, path, k)))
        self._pending = (path, d_line)

    def _exit_ok(self, ctx: TickContext, path: tuple[LaneIndex, ...], k: int) -> bool:
        """Whether the lanes after ``path`` have room for this car and those ahead of it."""
        p = self.params
        need = self.LENGTH + p.jam_distance
        for h in ctx.junctions.holders(path[0]):
            if h != self.id:
                need += self.LENGTH + p.jam_distance
        free = 0.0
        e = k + 1 + len(path)
        for li in self.route_lanes[e: e + 3]:
            occ = ctx.occupancy.first_ahead(li, -_INF, self.id)
            if occ is not None:
                return free + occ.s - occ.half_length >= need
            free += self.graph.info(li).length
            if free >= need:
                return True
        return free >= need or e >= len(self.route_lanes)

    def _consider_lane_change(self, ctx: TickContext, info: LaneInfo) -> None:
        """MOBIL on multi-lane roads, away from junctions (:func:`mobil.choose_lane`)."""
        p = self.params
        if (self.timer < p.lane_change_delay or self.changing_from is not None
                or info.junction_id is not None or self.speed < 3.0
                or info.length - self.s < p.lane_change_min_remaining):
            return
        self.timer = 0.0
        if (best := choose_lane(self, ctx, self.desired_speed(info))) is not None:
            self.changing_from = self.lane_index
            self.route_lanes[self.route_pos:] = [best]  # the new lane, then a new walk
            self.on_state_update()

    def act(self, action: dict | str | None = None, granted: bool = False) -> None:
        """Phase 2: the acceleration and steering command (after the grants)."""
        p, v = self.params, self.speed
        info = self.graph.info(self.lane_index)
        v0 = self.desired_speed(info)
        a = idm_accel(p, v, v0)
        gap, v_lead = self._leader
        if gap < _INF:
            a = min(a, idm_accel(p, v, v0, gap, v - v_lead))
        stop = self._fixed_stop
        if self._pending is not None and not granted:
            stop = min(stop, self._pending[1])
        if stop < _INF:
            a = min(a, idm_accel(p, v, v0, max(stop, 0.0), v, s0=p.stop_line_gap))
            if stop < p.stop_line_gap + 0.5 and v < 1.0:
                a = -v / self._dt  # settle: IDM only creeps asymptotically to a standstill
        a = min(a, self._a_curve)
        if self.crash_t is not None:
            a = -p.max_decel
        a = max(-p.max_decel, min(a, p.comfort_acc_max))
        self.action = {"acceleration": a, "steering": self._steering()}

    def _steering(self) -> float:
        """highway-env's cascade (lateral -> heading -> steering) on the route's heading."""
        v = max(self.speed, 0.5)
        lat_speed = -self.KP_LATERAL * self.lat
        heading_cmd = math.asin(max(-1.0, min(1.0, lat_speed / v)))
        ref = self.route_heading(v * self.TAU_PURSUIT + 0.5) + max(-0.3, min(0.3, heading_cmd))
        err = (ref - self.heading + math.pi) % (2.0 * math.pi) - math.pi
        rate = self.KP_HEADING * err
        slip = math.asin(max(-1.0, min(1.0, 0.5 * self.LENGTH / v * rate)))
        steer = math.atan(2.0 * math.tan(slip))
        return max(-self.MAX_STEERING_ANGLE, min(self.MAX_STEERING_ANGLE, steer))

    def step(self, dt: float) -> None:
        """Bicycle update; the acceleration is clamped so the speed stays >= 0."""
        self.timer += dt
        a = max(float(self.action["acceleration"]), -self.speed / dt)
        delta = float(self.action["steering"])
        beta = math.atan(0.5 * math.tan(delta))
        v = self.speed
        h = self.heading + beta
        self.position = self.position + np.array([math.cos(h), math.sin(h)]) * (v * dt)
        self.heading = (self.heading + v * math.sin(beta) / (0.5 * self.LENGTH) * dt
                        + math.pi) % (2.0 * math.pi) - math.pi
        self.speed = max(0.0, v + a * dt)
        self.odometer += v * dt
        self.on_state_update()

    def occupancy_entries(self) -> list[tuple[LaneIndex, Occupant]]:
        """Where this car is registered for others' leader search."""
        occ = Occupant(self.s, self.id, 0.5 * self.LENGTH, self.speed, self)
        out = [(self.lane_index, occ)]
        if self.route_pos > 0 and self.s < occ.half_length + 0.5:
            prev = self.route_lanes[self.route_pos - 1]
            out.append((prev, Occupant(self.graph.info(prev).length + self.s, self.id,
                                       occ.half_length, self.speed, self)))
        if self.changing_from is not None:
            lane = self.graph.info(self.changing_from).lane
            s_old = float(lane.local_coordinates(self.position)[0])
            out.append((self.changing_from, Occupant(s_old, self.id, occ.half_length,
                                                     self.speed, self)))
        return out
