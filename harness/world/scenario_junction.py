"""Scenario events at junctions (:mod:`harness.world.scenarios`): a pedestrian or a
cyclist on the road the ego turns into (CARLA S4) and crossing traffic that meets the
ego inside the junction (S7-S10)."""

from __future__ import annotations

import math

import numpy as np

from harness.world.layout import LightState
from harness.world.scenario_base import RouteEvent, actor_xy
from harness.world.scenario_geometry import (
    cars_on_lanes,
    crossings,
    lane_s,
    next_junction,
    upstream,
)


class PedestrianInTurn(RouteEvent):
    """A pedestrian (or a slow cyclist) on the road the ego turns into (CARLA S4).

    Both wait until the ego enters the junction (so a red light does not spoil the
    timing). ``actor="pedestrian"`` crosses the exit road ``offset`` m past the
    junction at ``speed``, starting so that it reaches the ego's lane about ``lead``
    s before the ego does; ``actor="cyclist"`` appears ``offset + 6`` m past the
    junction on the ego's exit lane, rides ``ride`` m at ``cyclist_speed``, then
    joins the traffic at normal speed.
    """

    DEFAULTS = {**RouteEvent.DEFAULTS, "actor": "pedestrian", "offset": 4.0, "speed": 1.6,
                "cyclist_speed": 4.0, "ride": 40.0, "lead": 1.0}

    def start(self, world, s_ego: float) -> None:
        if self.params["actor"] not in ("pedestrian", "cyclist"):
            raise ValueError(f"pedestrian_in_turn: actor must be 'pedestrian' or 'cyclist', "
                             f"got {self.params['actor']!r}")
        span = next_junction(self.frame, world.graph, s_ego - 5.0)
        if span is None:
            self.skip(world, "no junction ahead")
            return
        self.event_s = span.exit_s + float(self.params["offset"])
        self._entry_s = span.entry_s
        self._waiting = True
        self._bike: int | None = None

    def update(self, world, s_ego: float) -> None:
        if self._bike is not None:
            car = world.vehicle(self._bike) if actor_xy(world, self._bike) else None
            if car is not None and car.odometer >= float(self.params["ride"]):
                world.set_target_speed(self._bike, None)
                self._bike = None
        if not self._waiting or s_ego < self._entry_s - 3.0:
            return  # not before the ego is committed to its turn (not held at a light)
        p, fr = self.params, self.frame
        s = self.event_s
        if p["actor"] == "cyclist":
            lanes = fr.lanes_from(s + 6.0, world.graph)
            v = float(p["cyclist_speed"])
            self._bike = world.spawn_scripted_vehicle(
                lanes[0], lane_s(world.map, lanes[0], fr.pose_at(s + 6.0)[:2]), v,
                route=lanes, target_speed=v, bicycle=True)
            self.actor_ids.append(self._bike)
            self._waiting = False
            return
        w = float(world.map.lane(fr.lane_at(s)).width_at(0.0))
        start_lat, walk, speed = -(0.5 * w + 2.0), 2.0 * w + 4.0, float(p["speed"])
        t_ego = (s - s_ego) / max(world.ego.speed, 4.0)  # when the ego reaches the crossing
        t_ped = (abs(start_lat) - 1.0 + 3.0) / speed  # curb walk + to the ego's lane
        if t_ego > t_ped + float(p["lead"]):
            return
        yaw = fr.pose_at(s)[2]
        a = np.array(fr.point_beside(s, start_lat))
        back = a - 3.0 * np.array([math.cos(yaw), math.sin(yaw)])  # along the curb
        b = np.array(fr.point_beside(s, start_lat + walk))
        self.actor_ids.append(world.spawn_scripted_pedestrian(np.stack([back, a, b]), speed))
        self._waiting = False


class CrossingTraffic(RouteEvent):
    """A car crossing the ego's junction path, timed to meet the ego (CARLA S7-S10).

    Params: ``speed`` of the crossing car; ``side`` (``"any"``, ``"left"``,
    ``"right"``); ``delay`` (s) added to its arrival; ``obey_rules`` (False: it
    neither stops nor yields); ``hold`` (s) how long lights stay forced;
    ``sync_until`` (m): its speed is re-timed every tick to meet the ego until it
    is this close to the conflict point (0: never). At an all-way stop the car is
    sent once the ego has stopped at its line.
    """

    DEFAULTS = {**RouteEvent.DEFAULTS, "speed": 8.0, "side": "any", "delay": 0.0,
                "obey_rules": False, "hold": 25.0, "cleanup": 30.0, "sync_until": 12.0}
    FORCE_LIGHTS = False
    START_ACCEL = 2.0
    """Expected acceleration of an ego starting from standstill (arrival timing), m/s^2."""

    def start(self, world, s_ego: float) -> None:
        self._span = next_junction(self.frame, world.graph, s_ego)
        self._forced: list[int] = []
        self.car: int | None = None
        self._stopped = False
        if self._span is None:
            self.skip(world, "no junction ahead")
            return
        self.event_s = self._span.exit_s

    def _ego_arrival(self, world, d: float) -> float:
        v = world.ego.speed
        if v < 1.0:
            return math.sqrt(2.0 * max(d, 0.0) / self.START_ACCEL)
        return d / max(v, 5.0)

    def _try_spawn(self, world, s_ego: float) -> None:
        span, p = self._span, self.params
        ctl = world.map.control_for_lane(span.approach)
        stop_sign = ctl is not None and not hasattr(ctl, "group")
        if s_ego > span.entry_s - (0.0 if stop_sign else 8.0):
            self.skip(world, "no crossing approach came free before the ego reached the junction")
            return
        if stop_sign:  # wait for the ego's stop at its line
            self._stopped |= world.ego.speed < 0.1 and span.entry_s - s_ego < 12.0
            if not self._stopped:
                return
        want = {"left": 1, "right": -1}.get(str(p["side"]))
        v = float(p["speed"])
        for c in crossings(world.map, world.graph, self.frame, span):
            if want is not None and c.side != want:
                continue
            t_meet = self._ego_arrival(world, c.s_on_route - s_ego) + float(p["delay"])
            run_up = v * t_meet - c.s_on_connector
            if run_up < 5.0:
                continue
            lanes, s0 = upstream(world.graph, c.approach, run_up)
            if cars_on_lanes(world, lanes, s0 - 10.0):
                continue  # its approach is occupied (a queue): try another
            route = lanes + [c.connector] + list(world.graph.info(c.connector).successors[:1])
            self.car = world.spawn_scripted_vehicle(lanes[0], s0, v, route=route,
                                                    obey_rules=bool(p["obey_rules"]),
                                                    target_speed=v)
            self.actor_ids.append(self.car)
            self._crossing, self._lanes = c, lanes + [c.connector]
            if self.FORCE_LIGHTS:
                self._force(world, span)
            return

    def _force(self, world, span) -> None:
        """Ego's light green, every other light of the junction red (a car runs one)."""
        ego_ctl = world.map.control_for_lane(span.approach)
        for tl in world.map.traffic_lights:
            if tl.junction_id != span.junction_id:
                continue
            mine = ego_ctl is not None and tl.id == ego_ctl.id
            world.signals.force_light(tl.id, LightState.GREEN if mine else LightState.RED)
            self._forced.append(tl.id)

    def _sync(self, world, s_ego: float) -> None:
        """Scenario-runner ``SyncArrival``: set the crossing car's speed so that it
        reaches the conflict point when the ego does, until it is ``sync_until`` m
        from it (then it keeps its speed)."""
        try:
            car = world.vehicle(self.car)
        except KeyError:
            return
        li = tuple(car.lane_index)
        if li not in self._lanes:
            return
        k = self._lanes.index(li)
        d_car = sum(world.graph.info(x).length for x in self._lanes[k:-1]) - car.s
        d_car += self._crossing.s_on_connector
        d_ego = self._crossing.s_on_route - s_ego
        if d_car < float(self.params["sync_until"]) or d_ego < 0.0:
            return
        v = float(self.params["speed"])
        want = d_car / max(self._ego_arrival(world, d_ego), 0.1)
        world.set_target_speed(self.car, float(np.clip(want, 0.5 * v, 1.6 * v)))

    def update(self, world, s_ego: float) -> None:
        if self.car is None:
            self._try_spawn(world, s_ego)
        elif float(self.params["sync_until"]) > 0:
            self._sync(world, s_ego)
        if self._forced and (world.t - self.started_t > float(self.params["hold"])
                             or s_ego > self.event_s):
            self._release(world)

    def _release(self, world) -> None:
        for lid in self._forced:
            world.signals.force_light(lid, None)
        self._forced = []

    def skip(self, world, why: str) -> None:
        self._release(world)
        super().skip(world, why)

    def finish(self, world) -> None:
        self._release(world)
        super().finish(world)


class RedLightRunner(CrossingTraffic):
    """At a signalised junction: the ego has green, the crossing car runs its red."""

    FORCE_LIGHTS = True


class UnsignalisedCrossing(CrossingTraffic):
    """At an uncontrolled (or stop) junction: the crossing car does not yield."""
