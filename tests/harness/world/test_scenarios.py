"""Scenario events in the real world (town01, no background actors): each one
spawns at its trigger and acts. The ego is driven by a tiny route follower."""

import math

import numpy as np
import pytest

from harness.world.config import EMPTY
from harness.world.control import VehicleControl
from harness.world.layout import LightState
from harness.world.scenario_geometry import RouteFrame, first_crossing, lane_polyline
from harness.world.scenarios import (
    EVENTS,
    ScenarioStatus,
    build_events,
    install_scenarios,
)
from harness.world.state import ActorClass
from harness.world.world import World
from routes.spec import RouteSpec, ScenarioSpec

EAST = ((20.0, 258.2), (500.0, 258.2))  # J9 signal at s ~ 102, J10 all-way stop at ~232
TURN = ((20.0, 258.2), (258.0, 500.0))  # turns at J9 (signal) at s ~ 102
STEM = ((128.25, 110.0), (220.0, -1.75))  # stop sign, left turn at J0 (uncontrolled) ~ 102


class Driver:
    """Pure pursuit on the route at ``speed``; stops (and holds) at ``stop_s``."""

    def __init__(self, world, speed=6.0):
        self.w, self.speed, self.stop_s = world, speed, None
        self.frame = RouteFrame(world.route)

    @property
    def s(self):
        return float(self.frame.s[self.w.route_index])

    def control(self):
        e = self.w.ego
        x, y, _ = self.frame.pose_at(self.s + 6.0)
        ang = math.atan2(y - e.y, x - e.x) - e.yaw
        ang = (ang + math.pi) % (2 * math.pi) - math.pi
        steer = float(np.clip(-ang / math.radians(35.0) * 1.5, -1, 1))
        target = self.speed
        if self.stop_s is not None:
            target = min(target, math.sqrt(max(2 * 2.5 * (self.stop_s - self.s), 0.0)))
        if target < 0.3:
            return VehicleControl(brake=1.0, steer=steer)
        if e.speed > target:
            return VehicleControl(brake=min(1.0, 0.5 * (e.speed - target)), steer=steer)
        return VehicleControl(throttle=min(1.0, 0.5 * (target - e.speed) + 0.1), steer=steer)

    def run(self, seconds, until=None, each=None):
        for _ in range(int(round(seconds / self.w.config.dt))):
            self.w.step(self.control())
            if each is not None:
                each(self.w)
            if until is not None and until(self.w):
                return True
        return False


def _world(keypoints, *specs):
    w = World(EMPTY)
    route = RouteSpec("t", "town01", keypoints, traffic_density=0.0, pedestrian_density=0.0,
                      scenarios=tuple(specs), seed=5)
    w.reset(route, 5)
    events = install_scenarios(w, route)
    return w, events


def _actor(w, aid):
    a = w._state().actors
    k = np.flatnonzero(a.id == aid)
    return None if not len(k) else {f: getattr(a, f)[k[0]] for f in ("cls", "x", "y", "yaw",
                                                                      "speed")}


def _route_coords(frame, x, y):
    """(s, lateral) of a point against the route (nearest point, left > 0)."""
    p = frame.route.points
    i = int(np.argmin(np.hypot(p[:, 0] - x, p[:, 1] - y)))
    yaw = frame.route.yaw[i]
    dx, dy = x - p[i, 0], y - p[i, 1]
    return (float(frame.s[i] + dx * math.cos(yaw) + dy * math.sin(yaw)),
            float(-dx * math.sin(yaw) + dy * math.cos(yaw)))


def test_build_rejects_unknown_kind_and_param():
    with pytest.raises(ValueError, match="unknown scenario kind"):
        build_events([ScenarioSpec("teleport", 10.0)])
    with pytest.raises(ValueError, match="unknown params"):
        build_events([ScenarioSpec("leading_brake", 10.0, {"decell": 3.0})])
    from routes.load import SCENARIO_KINDS
    assert set(EVENTS) == set(SCENARIO_KINDS)


def test_leading_vehicle_appears_and_brakes_at_decel():
    w, (ev,) = _world(EAST, ScenarioSpec("leading_brake", 20.0, {
        "gap": 25.0, "speed": 7.0, "drive": 20.0, "decel": 4.0, "wait": 2.0}))
    d = Driver(w, speed=5.0)
    d.run(10.0, until=lambda w: ev.status is ScenarioStatus.ACTIVE)
    assert ev.status is ScenarioStatus.ACTIVE and 20.0 <= d.s < 21.0
    car = _actor(w, ev.actor_ids[0])
    s_car, lat = _route_coords(d.frame, car["x"], car["y"])
    assert car["cls"] == ActorClass.VEHICLE and abs(lat) < 0.3
    assert s_car - d.s == pytest.approx(25.0, abs=1.5)
    assert car["speed"] == pytest.approx(7.0, abs=0.1)
    d.stop_s = d.s + 2.0  # the ego stays back
    speeds = []
    d.run(12.0, each=lambda w: speeds.append((w.t, _actor(w, ev.actor_ids[0])["speed"])))
    sp = np.array(speeds)
    first_stop = int(np.argmax(sp[:, 1] < 0.05))
    braking = sp[:first_stop][(sp[:first_stop, 1] < 6.0) & (sp[:first_stop, 1] > 1.0)]
    decel = -np.polyfit(braking[:, 0], braking[:, 1], 1)[0]
    assert decel == pytest.approx(4.0, rel=0.1)
    stopped = sp[sp[:, 1] < 0.05]
    assert len(stopped) and sp[-1, 1] > 1.0  # stopped, waited, drove on
    assert 1.9 <= stopped[-1, 0] - stopped[0, 0] <= 2.3


def test_pedestrian_steps_out_from_behind_parked_car():
    w, (ev,) = _world(EAST, ScenarioSpec("pedestrian_behind_parked", 30.0,
                                         {"distance": 20.0, "speed": 2.0}))
    d = Driver(w)
    d.run(10.0, until=lambda w: ev.actor_ids)  # prepared 70 m before the trigger: at once
    car = _actor(w, ev.actor_ids[0])
    s_car, lat_car = _route_coords(d.frame, car["x"], car["y"])
    assert car["cls"] == ActorClass.PARKED and s_car == pytest.approx(50.0, abs=0.5)
    assert lat_car < -(3.5 / 2 + 0.9)  # at the curb, clear of the ego's lane
    assert len(ev.actor_ids) == 1
    d.run(10.0, until=lambda w: ev.status is ScenarioStatus.ACTIVE)
    d.stop_s = d.s + 8.0
    ped_id = ev.actor_ids[1]
    lats = []
    d.run(6.0, each=lambda w: lats.append(_route_coords(d.frame, _actor(w, ped_id)["x"],
                                                         _actor(w, ped_id)["y"])))
    lats = np.array(lats)
    assert _actor(w, ped_id)["cls"] == ActorClass.PEDESTRIAN
    assert lats[0, 1] < -1.5 and lats[-1, 1] > 1.5  # walked across the ego's lane
    assert np.abs(lats[:, 0] - (50.0 + 2.3 + 0.8)).max() < 0.5  # just past the car's nose


@pytest.mark.parametrize("actor", ["pedestrian", "cyclist"])
def test_actor_on_the_road_the_ego_turns_into(actor):
    w, (ev,) = _world(TURN, ScenarioSpec("pedestrian_in_turn", 80.0, {"actor": actor}))
    w.signals.force_light(w.map.control_for_lane(w.route.lane_indices[95]).id,
                          LightState.GREEN)
    d = Driver(w, speed=5.0)
    d.run(30.0, until=lambda w: ev.actor_ids)
    assert ev.actor_ids and d.s >= ev._entry_s - 3.0  # only once the ego is in the turn
    a = _actor(w, ev.actor_ids[0])
    s_a, lat = _route_coords(d.frame, a["x"], a["y"])
    assert s_a > ev._entry_s  # on the exit road
    if actor == "cyclist":
        assert a["cls"] == ActorClass.BICYCLE and abs(lat) < 0.5 and a["speed"] > 3.0
    else:
        assert a["cls"] == ActorClass.PEDESTRIAN and lat < -2.0
        d.stop_s = d.s + 3.0
        d.run(8.0)
        a = _actor(w, ev.actor_ids[0])
        assert _route_coords(d.frame, a["x"], a["y"])[1] > 2.0  # crossed the exit road


def test_lane_obstacle_blocks_the_lane_then_is_removed():
    w, (ev,) = _world(EAST, ScenarioSpec("lane_obstacle", 130.0, {"distance": 40.0}))
    d = Driver(w, speed=8.0)
    for tl in w.map.traffic_lights:  # keep J9 green for the follower
        w.signals.force_light(tl.id, LightState.GREEN)
    d.run(40.0, until=lambda w: ev.actor_ids)
    ob = _actor(w, ev.actor_ids[0])
    s_o, lat = _route_coords(d.frame, ob["x"], ob["y"])
    assert ob["cls"] == ActorClass.PARKED and abs(lat) < 0.1
    assert s_o - d.s == pytest.approx(40.0, abs=1.0) and d.s >= 130.0
    assert w.map.in_junction((ob["x"], ob["y"])) is None
    assert ev.status is ScenarioStatus.ACTIVE


def test_red_light_runner_runs_its_red_across_a_green_ego():
    w, (ev,) = _world(EAST, ScenarioSpec("red_light_runner", 60.0, {"sync_until": 0.0}))
    d = Driver(w, speed=6.0)
    d.run(20.0, until=lambda w: ev.status is not ScenarioStatus.PENDING)
    assert ev.status is ScenarioStatus.ACTIVE and ev.car is not None
    span = ev._span
    ego_light = w.map.control_for_lane(span.approach).id
    states = w.signals.states(w.t)
    others = [tl.id for tl in w.map.traffic_lights
              if tl.junction_id == span.junction_id and tl.id != ego_light]
    assert states[ego_light] is LightState.GREEN
    assert all(states[i] is LightState.RED for i in others)
    car = w.vehicle(ev.car)
    assert not car.obey_rules
    d.stop_s = span.entry_s - 8.0  # the ego waits; the runner goes through its red
    poly = lane_polyline(w.map, ev._crossing.connector)
    crossed = d.run(15.0, until=lambda w: tuple(w.vehicle(ev.car).lane_index)
                    == ev._crossing.connector)
    assert crossed and w.signals.light_state(
        w.map.control_for_lane(ev._crossing.approach).id, w.t) is LightState.RED
    assert first_crossing(d.frame.route.points, poly) is not None  # it cuts the ego's path


def test_unsignalised_crossing_car_sent_after_the_stop_and_crosses_the_path():
    w, (ev,) = _world(STEM, ScenarioSpec("unsignalised_crossing", 70.0))
    d = Driver(w, speed=6.0)
    d.stop_s = 101.0  # the stop line of the stem's stop sign
    d.run(25.0, until=lambda w: ev.actor_ids)
    assert ev.actor_ids and w.ego.speed < 0.1  # sent once the ego stood at its line
    car = w.vehicle(ev.car)
    assert not car.obey_rules and car.speed > 5.0
    c = ev._crossing
    reached = d.run(15.0, until=lambda w: tuple(w.vehicle(ev.car).lane_index) == c.connector)
    assert reached


def test_skipped_without_a_junction_ahead():
    w, (ev,) = _world(((131.75, 20.0), (131.75, 110.0)),
                      ScenarioSpec("red_light_runner", 10.0))
    Driver(w).run(5.0)
    assert ev.status is ScenarioStatus.SKIPPED and "junction" in ev.note
    assert ev.actor_ids == []


def _background_car_ahead(w, frame, s, speed):
    """A background (not scripted) car on the route's lane at route arc length ``s``."""
    from harness.world.scenario_geometry import lane_s

    li = frame.lane_at(s)
    return w.traffic.spawn_vehicle(li, lane_s(w.map, li, frame.pose_at(s)[:2]), speed)


def test_leading_brake_adopts_the_car_already_ahead():
    w, (ev,) = _world(EAST, ScenarioSpec("leading_brake", 20.0, {"drive": 10.0,
                                                                  "decel": 4.0}))
    d = Driver(w, speed=5.0)
    d.run(10.0, until=lambda w: d.s >= 17.0)
    car = _background_car_ahead(w, d.frame, d.s + 20.0, 5.0)
    d.run(10.0, until=lambda w: ev.status is ScenarioStatus.ACTIVE)
    assert ev.car == car.id and ev.actor_ids == []  # adopted, not spawned
    d.stop_s = d.s + 2.0
    d.run(8.0, until=lambda w: car.speed < 0.05)
    assert car.speed < 0.05 and ev._phase == "brake"


def _obstacle_in_traffic():
    """A lane_obstacle at s = 130 on EAST, green lights, the ego driven to s = 125."""
    w, (ev,) = _world(EAST, ScenarioSpec("lane_obstacle", 130.0, {"distance": 40.0}))
    for tl in w.map.traffic_lights:
        w.signals.force_light(tl.id, LightState.GREEN)
    d = Driver(w, speed=8.0)
    d.run(40.0, until=lambda w: d.s >= 125.0)
    return w, ev, d


def test_lane_obstacle_in_traffic_breaks_down_the_car_ahead():
    """... and repairs it when a car gets between: that car cannot pass it, nor can the
    ego queued behind it, so both would wait for ever (it deadlocked town05-long-like)."""
    w, ev, d = _obstacle_in_traffic()
    car = _background_car_ahead(w, d.frame, d.s + 32.0, 6.0)
    d.run(10.0, until=lambda w: getattr(ev, "_broken", None) is not None)
    assert ev._broken == car.id and ev.actor_ids == [] and car.speed_override == 0.0
    d.stop_s = d.s + 5.0
    d.run(6.0)
    assert car.speed < 0.05 and ev._broken == car.id  # stopped in its lane, stays broken
    cut_in = _background_car_ahead(w, d.frame, 0.5 * (d.s + ev.event_s), 0.0)
    d.run(0.5)
    assert ev._broken is None and car.speed_override is None  # repaired: it drives on
    d.run(8.0)
    assert car.speed > 1.0 and cut_in.speed > 1.0


def test_lane_obstacle_holds_oncoming_traffic_to_open_a_gap():
    w, (ev,) = _world(EAST, ScenarioSpec("lane_obstacle", 130.0, {"distance": 40.0,
                                                                   "hold_max": 5.0}))
    for tl in w.map.traffic_lights:
        w.signals.force_light(tl.id, LightState.GREEN)
    d = Driver(w, speed=8.0)
    d.run(40.0, until=lambda w: ev.actor_ids)
    s_obs = ev.event_s
    # an oncoming car on the opposite lane, 70 m beyond the obstacle
    x, y = d.frame.point_beside(s_obs + 70.0, 3.5)
    q = w.map.lane_at((x, y), heading=math.pi)
    car = w.traffic.spawn_vehicle(q.lane_index, q.s, 6.0)
    d.stop_s = s_obs - 8.0
    d.run(10.0, until=lambda w: car.id in ev._held)
    assert car.id in ev._held and car.speed_override == 0.0
    d.run(6.0)  # hold_max expired: released
    assert not ev._held and car.speed_override is None


def test_lane_obstacle_does_not_break_down_a_car_with_another_between():
    w, ev, d = _obstacle_in_traffic()
    far = _background_car_ahead(w, d.frame, d.s + 32.0, 6.0)
    near = _background_car_ahead(w, d.frame, d.s + 14.0, 6.0)  # between the ego and it
    d.speed = 6.0
    broken: set = set()
    d.run(3.0, each=lambda w: broken.add(getattr(ev, "_broken", None)))
    assert broken == {None} and ev.status is ScenarioStatus.ACTIVE
    assert far.speed_override is None and near.speed_override is None
