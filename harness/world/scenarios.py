"""Scenario events: analogues of CARLA's route Scenarios 1-10 (metrics spec §2.12).

Each :class:`routes.spec.ScenarioSpec` becomes one event object with the World's
scenario hook ``on_tick(world)`` (see :mod:`harness.world.world`). An event waits
until the ego's progress along the dense route reaches ``trigger_s`` (static
props may be placed earlier, at ``prepare`` m before it, out of sight), then acts
through the World's scripted-actor API, and removes its actors once the ego is
well past. An event whose geometry does not fit (no junction ahead, no crossing
approach, no free spawn) is SKIPPED and does nothing.

=========================== ========================= ===================================
kind                        CARLA analogue            what happens at ``trigger_s``
=========================== ========================= ===================================
``leading_brake``           S2 FollowLeadingVehicle   a car appears ``gap`` m ahead on the
                            / S5                      ego's lane, drives ``drive`` m at
                                                      ``speed``, brakes at ``decel`` to a
                                                      stop, waits ``wait`` s, drives on
``pedestrian_behind_parked`` S3 DynamicObjectCrossing a pedestrian steps out from behind a
                                                      car parked at the curb ``distance``
                                                      m ahead and crosses at ``speed``
``pedestrian_in_turn``      S4 VehicleTurningRoute    a pedestrian (or a slow cyclist)
                                                      crosses the road the ego turns into
``lane_obstacle``           S6-like (obstacle in lane) a broken-down car in the ego's lane
                                                      ``distance`` m ahead
``red_light_runner``        S7-S9 SignalJunction...   ego's light held green; a car runs
                                                      the red on a crossing approach,
                                                      timed to meet the ego
``unsignalised_crossing``   S10 NoSignalJunction...   a car crosses an uncontrolled
                                                      junction without yielding, timed to
                                                      meet the ego
=========================== ========================= ===================================

Params (all optional, numbers in SI units) are listed on each class's
``DEFAULTS``; an unknown param name is a ``ValueError``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import replace
from typing import Any

import numpy as np

from harness.world.layout import LightState
from harness.world.scenario_geometry import (
    RouteFrame,
    cars_along,
    cars_on_lanes,
    crossings,
    lane_s,
    next_junction,
    upstream,
    vehicles_on,
)
from routes.spec import ScenarioSpec


class ScenarioStatus(enum.Enum):
    """Where a scenario event is in its life."""

    PENDING = "pending"  # waiting for the trigger
    ACTIVE = "active"  # acting
    DONE = "done"  # finished, its actors removed
    SKIPPED = "skipped"  # the route geometry did not fit; never acted


class RouteEvent:
    """Base of the scenario events: trigger by route progress, cleanup when passed.

    Attributes:
        spec: the ScenarioSpec. params: defaults updated with ``spec.params``.
        status: a :class:`ScenarioStatus`. actor_ids: ids of the actors it spawned.
        started_t: simulation time of the trigger (None before).
        note: why it was skipped (empty otherwise).
    """

    DEFAULTS: dict[str, Any] = {"prepare": 0.0, "cleanup": 40.0}
    """Param defaults: ``prepare`` (m before the trigger to place static props) and
    ``cleanup`` (m past the event point after which its actors are removed)."""
    FAR = 40.0
    """Actors are removed only when at least this far from the ego, m."""

    def __init__(self, spec: ScenarioSpec) -> None:
        unknown = set(spec.params) - set(self.DEFAULTS)
        if unknown:
            raise ValueError(f"scenario {spec.kind!r}: unknown params {sorted(unknown)}; "
                             f"valid: {sorted(self.DEFAULTS)}")
        self.spec = spec
        self.params = {**self.DEFAULTS, **spec.params}
        self.status = ScenarioStatus.PENDING
        self.actor_ids: list[int] = []
        self.started_t: float | None = None
        self.note = ""
        self._frame: RouteFrame | None = None
        self._prepared = False
        self.event_s = float(spec.trigger_s)

    # ------------------------------------------------------------------ hook
    def on_tick(self, world) -> None:
        """The World's per-tick hook."""
        if self.status in (ScenarioStatus.DONE, ScenarioStatus.SKIPPED):
            return
        if self._frame is None or self._frame.route is not world.route:
            self._frame = RouteFrame(world.route)
        s_ego = float(self._frame.s[min(world.route_index, len(self._frame.s) - 1)])
        trigger = float(self.spec.trigger_s)
        if not self._prepared and s_ego >= trigger - float(self.params["prepare"]):
            self._prepared = True
            self.prepare(world, s_ego)
        if self.status is ScenarioStatus.PENDING and s_ego >= trigger:
            self.started_t = world.t
            self.status = ScenarioStatus.ACTIVE
            self.start(world, s_ego)
        if self.status is ScenarioStatus.ACTIVE:
            self.update(world, s_ego)
            if s_ego > self.event_s + float(self.params["cleanup"]) and self.finished(world):
                self.finish(world)

    # ------------------------------------------------------------------ parts
    def prepare(self, world, s_ego: float) -> None:
        """Place static props (default: nothing)."""

    def start(self, world, s_ego: float) -> None:
        """Act at the trigger."""

    def update(self, world, s_ego: float) -> None:
        """Act every tick while ACTIVE."""

    def finished(self, world) -> bool:
        """Whether the actors may be removed now: all at least ``FAR`` m from the ego."""
        return all(_far_from_ego(world, aid, self.FAR) for aid in self.actor_ids)

    def finish(self, world) -> None:
        """Remove the actors and release anything held."""
        for aid in self.actor_ids:
            world.remove_actor(aid)
        self.status = ScenarioStatus.DONE

    def skip(self, world, why: str) -> None:
        """Give up: remove anything spawned and do nothing more."""
        for aid in self.actor_ids:
            world.remove_actor(aid)
        self.actor_ids = []
        self.note = why
        self.status = ScenarioStatus.SKIPPED

    @property
    def frame(self) -> RouteFrame:
        """The route frame (after the first tick)."""
        assert self._frame is not None
        return self._frame


def _actor_xy(world, actor_id: int) -> tuple[float, float] | None:
    """Where a scripted actor is, or None once it is gone."""
    for v in world.traffic.vehicles:
        if v.id == actor_id:
            return float(v.position[0]), float(v.position[1])
    for p in world.pedestrians.pedestrians:
        if p.id == actor_id:
            return p.x, p.y
    for o in world.statics:
        if o.id == actor_id:
            return o.box.x, o.box.y
    return None


def _far_from_ego(world, actor_id: int, radius: float) -> bool:
    xy = _actor_xy(world, actor_id)
    return xy is None or math.hypot(xy[0] - world.ego.x, xy[1] - world.ego.y) > radius


class LeadingBrake(RouteEvent):
    """A leading car that brakes hard to a stop (CARLA S2 / S5)."""

    DEFAULTS = {**RouteEvent.DEFAULTS, "gap": 25.0, "speed": 7.0, "drive": 30.0,
                "decel": 5.0, "wait": 4.0, "cleanup": 60.0}

    def start(self, world, s_ego: float) -> None:
        p, fr = self.params, self.frame
        for extra in (0.0, 8.0, 16.0):
            s = s_ego + float(p["gap"]) + extra
            lanes = fr.lanes_from(s, world.graph)
            if not lanes or world.graph.junction_of(lanes[0]) is not None:
                continue
            s_lane = lane_s(world.map, lanes[0], fr.pose_at(s)[:2])
            if vehicles_on(world, lanes[0], s_lane - 12.0, s_lane + 12.0) == 0:
                break
        else:
            self.skip(world, "no free spot ahead of the ego")
            return
        v = float(p["speed"])
        self.car = world.spawn_scripted_vehicle(lanes[0], s_lane, v, route=lanes,
                                                target_speed=v)
        self.actor_ids.append(self.car)
        self._odo0 = world.vehicle(self.car).odometer
        self._phase, self._stop_t = "drive", None
        self.event_s = s + float(p["drive"])

    def update(self, world, s_ego: float) -> None:
        try:
            car = world.vehicle(self.car)
        except KeyError:
            self.status = ScenarioStatus.DONE
            return
        p = self.params
        if self._phase == "drive" and car.odometer - self._odo0 >= float(p["drive"]):
            self._params0 = car.params
            decel = float(p["decel"])
            car.params = replace(car.params, max_decel=decel,
                                 comfort_decel=min(car.params.comfort_decel, decel))
            world.set_target_speed(self.car, 0.0)
            self._phase = "brake"
        elif self._phase == "brake" and car.speed < 0.05:
            self._stop_t = self._stop_t if self._stop_t is not None else world.t
            if world.t - self._stop_t >= float(p["wait"]):
                car.params = self._params0
                world.set_target_speed(self.car, None)
                self._phase = "go"

    def finished(self, world) -> bool:
        return self._phase == "go" and super().finished(world)


class PedestrianBehindParked(RouteEvent):
    """A pedestrian stepping out from behind a car parked at the curb (CARLA S3)."""

    DEFAULTS = {**RouteEvent.DEFAULTS, "distance": 18.0, "speed": 2.0, "prepare": 70.0,
                "car_length": 4.6, "car_width": 1.9}

    def _curb_offset(self, world, s: float) -> float:
        """Lateral offset (right < 0) of the curb-side parking position at ``s``."""
        li = self.frame.lane_at(s)
        w = float(world.map.lane(li).width_at(0.0))
        right = li
        n = 0
        while world.map.right_neighbour(right) is not None:
            right = world.map.right_neighbour(right)
            n += 1
        return -(n * w + 0.5 * w + 0.2 + 0.5 * float(self.params["car_width"]))

    def prepare(self, world, s_ego: float) -> None:
        p = self.params
        self.event_s = float(self.spec.trigger_s) + float(p["distance"])
        s = self.event_s
        self._lat = self._curb_offset(world, s)
        x, y = self.frame.point_beside(s, self._lat)
        yaw = self.frame.pose_at(s)[2]
        self.actor_ids.append(world.spawn_static_obstacle(
            x, y, yaw, float(p["car_length"]), float(p["car_width"])))

    def start(self, world, s_ego: float) -> None:
        p, fr = self.params, self.frame
        s = self.event_s + 0.5 * float(p["car_length"]) + 0.8
        w = float(world.map.lane(fr.lane_at(s)).width_at(0.0))
        path = np.array([fr.point_beside(s, self._lat), fr.point_beside(s, 1.5 * w + 2.0)])
        self.actor_ids.append(world.spawn_scripted_pedestrian(path, float(p["speed"])))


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
            car = world.vehicle(self._bike) if _actor_xy(world, self._bike) else None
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


class LaneObstacle(RouteEvent):
    """A broken-down car blocking the ego's lane (CARLA S6-like / construction)."""

    DEFAULTS = {**RouteEvent.DEFAULTS, "distance": 40.0, "length": 4.6, "width": 2.0,
                "lateral": 0.0, "give_up": 100.0, "cleanup": 25.0}

    def update(self, world, s_ego: float) -> None:
        if self.actor_ids:
            return
        p, fr = self.params, self.frame
        if s_ego > float(self.spec.trigger_s) + float(p["give_up"]):
            self.skip(world, "the lane ahead never came free")
            return
        s = s_ego + float(p["distance"])
        half = 0.5 * float(p["length"]) + 6.0
        for ds in (-half, 0.0, half):
            if world.map.in_junction(fr.pose_at(s + ds)[:2]) is not None:
                return  # wait until the spot is clear of junctions
        if cars_along(world, fr, s_ego + 3.0, s + half) > 0:
            return  # a car between the ego and the spot: try again next tick
        x, y = fr.point_beside(s, float(p["lateral"]))
        self.actor_ids.append(world.spawn_static_obstacle(
            x, y, fr.pose_at(s)[2], float(p["length"]), float(p["width"])))
        self.event_s = s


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
        if self.FORCE_LIGHTS:
            self._force(world, self._span)

    def _ego_arrival(self, world, d: float) -> float:
        v = world.ego.speed
        if v < 1.0:
            return math.sqrt(2.0 * max(d, 0.0) / self.START_ACCEL)
        return d / max(v, 5.0)

    def _try_spawn(self, world, s_ego: float) -> None:
        span, p = self._span, self.params
        if s_ego > span.entry_s:
            self.skip(world, "the ego entered the junction before a crossing car could start")
            return
        ctl = world.map.control_for_lane(span.approach)
        if ctl is not None and not hasattr(ctl, "group"):  # a stop sign: wait for the stop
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
            return
        if self._stopped or ctl is None or hasattr(ctl, "group"):
            self.skip(world, "no free crossing approach")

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


EVENTS: dict[str, type[RouteEvent]] = {
    "leading_brake": LeadingBrake,
    "pedestrian_behind_parked": PedestrianBehindParked,
    "pedestrian_in_turn": PedestrianInTurn,
    "lane_obstacle": LaneObstacle,
    "red_light_runner": RedLightRunner,
    "unsignalised_crossing": UnsignalisedCrossing,
}
"""Scenario kind -> event class (the kinds of ``routes.load.SCENARIO_KINDS``)."""


def build_events(specs) -> list[RouteEvent]:
    """One event per ScenarioSpec, in order. Raises ``ValueError`` on an unknown kind
    or param."""
    out = []
    for spec in specs:
        cls = EVENTS.get(spec.kind)
        if cls is None:
            raise ValueError(f"unknown scenario kind {spec.kind!r}; valid: {', '.join(EVENTS)}")
        out.append(cls(spec))
    return out


def install_scenarios(world, route_spec) -> list[RouteEvent]:
    """Build the events of ``route_spec.scenarios`` and register them on ``world``
    (call right after ``world.reset``). Returns the events."""
    events = build_events(route_spec.scenarios)
    for ev in events:
        world.add_scenario(ev)
    return events
