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

from dataclasses import replace

import numpy as np

from harness.world.scenario_base import RouteEvent, ScenarioStatus, actor_xy
from harness.world.scenario_geometry import (
    cars_along,
    first_car_ahead,
    lane_s,
    oncoming_cars,
    vehicles_on,
)
from harness.world.scenario_junction import (
    CrossingTraffic,
    PedestrianInTurn,
    RedLightRunner,
    UnsignalisedCrossing,
)


class LeadingBrake(RouteEvent):
    """A leading car that brakes hard to a stop (CARLA S2 / S5).

    At the trigger, the first car ahead of the ego on its route within ``gap + 16``
    m becomes the leader (dense traffic); without one, a car is spawned ``gap`` m
    ahead at ``speed``. After it has driven ``drive`` m it brakes at ``decel`` to a
    stop, waits ``wait`` s and drives on as ordinary traffic. If neither works by
    ``give_up`` m past the trigger, the event is skipped.
    """

    DEFAULTS = {**RouteEvent.DEFAULTS, "gap": 25.0, "speed": 7.0, "drive": 30.0,
                "decel": 5.0, "wait": 4.0, "cleanup": 60.0, "give_up": 60.0}

    def start(self, world, s_ego: float) -> None:
        self.car: int | None = None
        self._adopted = False

    def _find_leader(self, world, s_ego: float) -> None:
        p, fr = self.params, self.frame
        ahead = first_car_ahead(world, fr, s_ego + 6.0, s_ego + float(p["gap"]) + 16.0)
        if ahead is not None and world.graph.junction_of(tuple(ahead[0].lane_index)) is None:
            self.car, self._adopted = ahead[0].id, True
        else:
            for extra in (0.0, 8.0, 16.0):
                s = s_ego + float(p["gap"]) + extra
                lanes = fr.lanes_from(s, world.graph)
                if not lanes or world.graph.junction_of(lanes[0]) is not None:
                    continue
                s_lane = lane_s(world.map, lanes[0], fr.pose_at(s)[:2])
                if vehicles_on(world, lanes[0], s_lane - 12.0, s_lane + 12.0) == 0:
                    v = float(p["speed"])
                    self.car = world.spawn_scripted_vehicle(lanes[0], s_lane, v, route=lanes,
                                                            target_speed=v)
                    self.actor_ids.append(self.car)
                    break
            else:
                if s_ego > float(self.spec.trigger_s) + float(p["give_up"]):
                    self.skip(world, "no leader and no free spot ahead of the ego")
                return
        self._odo0 = world.vehicle(self.car).odometer
        self._phase, self._stop_t = "drive", None
        self.event_s = s_ego + float(p["gap"]) + float(p["drive"])

    def update(self, world, s_ego: float) -> None:
        if self.car is None:
            self._find_leader(world, s_ego)
            return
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
        return self.car is not None and self._phase == "go" and super().finished(world)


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


class LaneObstacle(RouteEvent):
    """A broken-down car blocking the ego's lane (CARLA S6-like / construction).

    From the trigger on, a static car is placed ``distance`` m ahead of the ego as
    soon as no car is between the ego and that spot, no junction is within
    ``clear_behind`` m before or ``clear_ahead`` m after it, and oncoming traffic
    beside it flows (no queue the ego could never pass). In
    dense traffic, the first car ahead within ``distance + 20`` m breaks down
    instead (one at least 28 m ahead, so that the ego stops with room to pull out, and
    only with no car between the two): it stops in its lane and stays until the ego has
    passed it, or until another car stands between the ego and it (background cars do
    not pass it, so the ego could never reach it). Skipped if neither happened by
    ``give_up`` m past the trigger.

    While the ego is within ``hold_from`` m behind the obstacle, oncoming cars
    between ``hold_gap`` and ``hold_gap + 70`` m beyond it are held (they stop and
    wait), so that a gap opens for the ego to pass on the opposite lane, as the
    leaderboard-2.0 obstacle scenarios do (``ChangeOppositeBehavior``); they are
    released when the ego is past the obstacle or after ``hold_max`` s.
    """

    DEFAULTS = {**RouteEvent.DEFAULTS, "distance": 40.0, "length": 4.6, "width": 2.0,
                "lateral": 0.0, "give_up": 100.0, "cleanup": 25.0, "hold_from": 30.0,
                "hold_gap": 30.0, "hold_max": 150.0, "clear_behind": 45.0,
                "clear_ahead": 25.0}

    def start(self, world, s_ego: float) -> None:
        self._broken: int | None = None
        self._placed = False
        self._held: set[int] = set()
        self._hold_t0: float | None = None

    def _oncoming_flows(self, world, s: float) -> bool:
        """No stopped or crawling (< 2 m/s) oncoming car beside the spot (from 15 m
        before to 40 m after it): a queue there would not let the ego pass."""
        w = float(world.map.lane(self.frame.lane_at(s)).width_at(0.0))
        cars = oncoming_cars(world, self.frame, s - 15.0, s + 40.0, 0.5 * w, 2.5 * w)
        return all(car.speed >= 2.0 for car in cars)

    def _clear_of_junctions(self, world, s: float) -> bool:
        """No junction within ``clear_behind`` m before the spot or ``clear_ahead`` m
        after it (the oncoming queue of the junction behind would block the pass)."""
        p = self.params
        ds = np.arange(-float(p["clear_behind"]), float(p["clear_ahead"]) + 0.1, 2.5)
        return all(world.map.in_junction(self.frame.pose_at(s + d)[:2]) is None for d in ds)

    def _hold_oncoming(self, world, s_ego: float) -> None:
        p = self.params
        done = s_ego > self.event_s + 5.0 or (
            self._hold_t0 is not None and world.t - self._hold_t0 > float(p["hold_max"]))
        if done:
            self._release(world)
            return
        if s_ego < self.event_s - float(p["hold_from"]):
            return
        self._hold_t0 = self._hold_t0 if self._hold_t0 is not None else world.t
        w = float(world.map.lane(self.frame.lane_at(self.event_s)).width_at(0.0))
        s0 = self.event_s + float(p["hold_gap"])
        for car in oncoming_cars(world, self.frame, s0, s0 + 70.0, 0.5 * w, 2.5 * w):
            if car.id not in self._held and not car.scripted:
                world.set_target_speed(car.id, 0.0)
                self._held.add(car.id)

    def _release(self, world) -> None:
        for cid in self._held:
            if actor_xy(world, cid) is not None:
                world.set_target_speed(cid, None)
        self._held = set()
        self._hold_t0 = -1e9  # never again

    def update(self, world, s_ego: float) -> None:
        if self._placed:
            self._hold_oncoming(world, s_ego)
        if self._broken is not None:
            # Repaired (drives on) once the ego has passed it, or as soon as another car
            # stands between the ego and it: that car cannot pass it, so the ego could
            # never reach the obstacle and the whole queue would wait for ever.
            passed = s_ego > self.event_s + 10.0
            if passed or cars_along(world, self.frame, s_ego + 3.0,
                                    self.event_s - 3.0) > 0:
                if actor_xy(world, self._broken) is not None:
                    world.set_target_speed(self._broken, None)
                self._broken = None
            return
        if self._placed:
            return
        p, fr = self.params, self.frame
        if s_ego > float(self.spec.trigger_s) + float(p["give_up"]):
            self.skip(world, "the lane ahead never came free")
            return
        s = s_ego + float(p["distance"])
        if cars_along(world, fr, s_ego + 3.0, s + 0.5 * float(p["length"]) + 6.0) == 0:
            if self._clear_of_junctions(world, s) and self._oncoming_flows(world, s):
                x, y = fr.point_beside(s, float(p["lateral"]))
                self.actor_ids.append(world.spawn_static_obstacle(
                    x, y, fr.pose_at(s)[2], float(p["length"]), float(p["width"])))
                self.event_s, self._placed = s, True
            return
        # far enough ahead that the ego stops well behind it, with room to pull out
        ahead = first_car_ahead(world, fr, s_ego + 28.0, s + 20.0)
        if ahead is None or not self._clear_of_junctions(world, ahead[1]) or \
                not self._oncoming_flows(world, ahead[1]):
            return
        car, s_car = ahead
        if car.scripted or cars_along(world, fr, s_ego + 3.0, s_car - 3.0) > 0:
            return  # another scenario's car, or a car between it and the ego
        world.set_target_speed(car.id, 0.0)
        self._broken, self.event_s, self._placed = car.id, s_car, True

    def finished(self, world) -> bool:
        return self._broken is None and not self._held and super().finished(world)

    def finish(self, world) -> None:
        self._release(world)
        super().finish(world)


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


__all__ = [
    "EVENTS", "CrossingTraffic", "LaneObstacle", "LeadingBrake", "PedestrianBehindParked",
    "PedestrianInTurn", "RedLightRunner", "RouteEvent", "ScenarioStatus",
    "UnsignalisedCrossing", "build_events", "install_scenarios",
]
