"""Closed-loop tests of the expert in a scripted world (tests/agents/conftest.py),
driven by the benchmark's own ego dynamics."""

import math

import numpy as np
import pytest

from agents.api import Track
from agents.expert import ExpertAgent
from agents.planning import Reason


def _agent(town_map=None, cls=ExpertAgent):
    a = cls()
    a.setup(None)
    a.town_map = town_map
    return a


def _log(w):
    return np.array(w.log)  # t, s, speed, lateral


def test_setup_track_and_no_sensors():
    a = _agent()
    assert a.track is Track.PRIVILEGED and a.sensors() == []


@pytest.mark.parametrize("left", [True, False])
@pytest.mark.parametrize("radius", [8.0, 25.0])
def test_follows_curves_within_half_a_metre_at_curve_speed(world_kit, left, radius):
    route = world_kit.curved(radius=radius, left=left)
    w = world_kit.ScriptedWorld(route)
    w.run(_agent(), 25.0)
    log = _log(w)
    on = log[log[:, 1] < route.length_m - 3]
    assert np.abs(on[:, 3]).max() < 0.5
    curve = log[(log[:, 1] > 32) & (log[:, 1] < 28 + radius * math.pi / 2)]
    assert curve[:, 2].max() < math.sqrt(2.5 * radius) * 1.1  # lateral accel ~2.5 m/s^2
    # stops at the end of the route, just past its last point
    assert log[-1, 2] == 0.0 and route.length_m < log[-1, 1] < route.length_m + 2.0


def test_stops_at_red_light_stop_line_then_goes_on_green(world_kit):
    ls = world_kit.LightState
    sig = world_kit.Signal(7, 60.0, lambda t: ls.RED if t < 20.0 else ls.GREEN)
    w = world_kit.ScriptedWorld(world_kit.straight(), signals=[sig])
    a = _agent()
    w.run(a, 19.0)
    front = w.ego_s_lat()[0] + 0.5 * w.ego.params.length
    assert w.ego.speed == 0.0 and a.last_plan.reason is Reason.LIGHT
    assert 59.0 < front < 60.0  # front bumper stopped just before the line
    w.run(a, 6.0)
    assert w.ego_s_lat()[0] > 70.0  # went on after the green


def test_runs_a_yellow_it_cannot_stop_for_but_stops_for_an_early_one(world_kit):
    ls = world_kit.LightState
    # Alone, the ego cruises at ~8.3 m/s with its front ~6 m before the line at
    # t = 7.9 s: stopping would need ~5.8 m/s^2 > the comfortable 3.
    late = world_kit.Signal(7, 60.0, lambda t: ls.GREEN if t < 7.9 else ls.YELLOW)
    w = world_kit.ScriptedWorld(world_kit.straight(), signals=[late])
    w.run(_agent(), 12.0)
    log = _log(w)
    assert log[log[:, 0] > 4.0, 2].min() > 7.0 and w.ego_s_lat()[0] > 70.0
    early = world_kit.Signal(7, 60.0, lambda t: ls.GREEN if t < 5.0 else ls.YELLOW)
    w = world_kit.ScriptedWorld(world_kit.straight(), signals=[early])
    w.run(_agent(), 12.0)
    assert w.ego.speed == 0.0 and w.ego_s_lat()[0] + 2.45 < 60.0


def test_full_stop_at_stop_sign_then_goes(world_kit):
    w = world_kit.ScriptedWorld(world_kit.straight(), signals=[world_kit.Signal(3, 50.0)])
    w.run(_agent(), 20.0)
    log = _log(w)
    front = log[:, 1] + 0.5 * w.ego.params.length
    stopped = (log[:, 2] < 0.1) & (log[:, 0] > 2.0)
    assert stopped.any()
    assert (front[stopped] < 50.0).all() and (front[stopped] > 46.0).all()
    assert log[-1, 1] > 80.0


def test_yields_to_crossing_pedestrian(world_kit):
    k = world_kit
    ped = k.actor(1, k.ActorClass.PEDESTRIAN, 40.0, -8.0, math.pi / 2, 1.4, start=1.0,
                  length=0.5, width=0.5)
    w = k.ScriptedWorld(k.straight(), actors=[ped])
    w.run(_agent(), 20.0)
    assert w.collisions == []
    assert _log(w)[60:, 2].min() < 0.5  # stopped (or nearly) for it
    assert w.ego_s_lat()[0] > 60.0  # and went on after it crossed


def _time_at_x(world_kit, x):
    """When the ego, alone, reaches ``x`` on the straight route."""
    w = world_kit.ScriptedWorld(world_kit.straight())
    w.run(_agent(), 20.0, until=lambda w: w.ego.x >= x)
    return w.t


def test_brakes_for_crossing_vehicle_predicted_to_collide(world_kit):
    k = world_kit
    t_star = _time_at_x(k, 60.0)
    # A car crossing the route at x = 60 that arrives exactly when the ego would.
    car = k.actor(2, k.ActorClass.VEHICLE, 60.0, -8.0 * t_star, math.pi / 2, 8.0)
    w = k.ScriptedWorld(k.straight(), actors=[car])
    a = _agent()
    reasons = []
    for _ in range(400):
        w.step(a)
        reasons.append(a.last_plan.reason)
    assert w.collisions == []
    assert Reason.FORECAST in reasons
    # It braked before the crossing car was in its corridor.
    first = reasons.index(Reason.FORECAST)
    assert Reason.OBSTACLE not in reasons[:first]


def test_no_brake_for_parallel_vehicles(world_kit):
    k = world_kit
    same = k.actor(3, k.ActorClass.VEHICLE, 10.0, 3.5, 0.0, 6.0)  # adjacent lane, overtaken
    oncoming = k.actor(4, k.ActorClass.VEHICLE, 150.0, 3.5, math.pi, 8.0)
    w = k.ScriptedWorld(k.straight(), actors=[same, oncoming])
    a = _agent()
    reasons = set()
    for _ in range(400):
        w.step(a)
        reasons.add(a.last_plan.reason)
    assert reasons <= {Reason.CRUISE}
    assert w.collisions == []


def test_follows_a_braking_leader_without_collision(world_kit):
    k = world_kit
    # Leader at 6 m/s brakes at 4 m/s^2 from t = 8 s to a stop.
    def pose(t):
        tb = max(t - 8.0, 0.0)
        tb = min(tb, 1.5)
        x = 30.0 + 6.0 * min(t, 8.0) + 6.0 * tb - 2.0 * tb * tb
        return x, 0.0, 0.0, max(6.0 - 4.0 * max(t - 8.0, 0.0), 0.0)
    w = k.ScriptedWorld(k.straight(), actors=[k.ScriptedActor(5, k.ActorClass.VEHICLE, pose)])
    w.run(_agent(), 20.0)
    assert w.collisions == []
    gap = pose(20.0)[0] - 2.4 - (w.ego.x + 2.45)
    assert w.ego.speed == 0.0 and 1.5 < gap < 7.5


def test_detours_around_lane_obstacle_onto_free_opposite_lane(world_kit):
    k = world_kit
    obstacle = k.actor(1, k.ActorClass.PARKED, 60.0, 0.0, 0.0, 0.0)
    w = k.ScriptedWorld(k.straight(), actors=[obstacle])
    w.run(_agent(k.TwoLaneMap(opposite=True)), 30.0)
    log = _log(w)
    assert w.collisions == []
    assert log[:, 3].max() > 3.0  # went onto the other lane
    assert abs(log[-1, 3]) < 0.3 and log[-1, 1] > 150.0  # and came back


def test_waits_for_oncoming_traffic_before_detour(world_kit):
    k = world_kit
    obstacle = k.actor(1, k.ActorClass.PARKED, 60.0, 0.0, 0.0, 0.0)
    oncoming = k.actor(2, k.ActorClass.VEHICLE, 160.0, 3.5, math.pi, 8.0)
    w = k.ScriptedWorld(k.straight(), actors=[obstacle, oncoming])
    w.run(_agent(k.TwoLaneMap(opposite=True)), 30.0)
    assert w.collisions == []
    log = _log(w)
    # on the other lane only after the oncoming car passed the obstacle (t > 12.5 s)
    assert (log[log[:, 3] > 1.0, 0] > 100.0 / 8.0).all()
    assert log[-1, 1] > 100.0


def test_no_detour_without_a_map(world_kit):
    k = world_kit
    obstacle = k.actor(1, k.ActorClass.PARKED, 60.0, 0.0, 0.0, 0.0)
    w = k.ScriptedWorld(k.straight(), actors=[obstacle])
    w.run(_agent(None), 20.0)
    assert w.collisions == [] and w.ego.speed == 0.0
    assert 60.0 - 2.4 - (w.ego.x + 2.45) > 2.0


def test_lane_change_detour_waits_for_a_car_coming_up_behind(world_kit):
    k = world_kit
    obstacle = k.actor(1, k.ActorClass.PARKED, 60.0, 0.0, 0.0, 0.0)
    # a fast car on the free same-direction lane, starting behind the ego
    fast = k.actor(2, k.ActorClass.VEHICLE, -60.0, 3.5, 0.0, 12.0)
    w = k.ScriptedWorld(k.straight(), actors=[obstacle, fast])
    w.run(_agent(k.TwoLaneMap(opposite=False)), 30.0)
    log = _log(w)
    assert w.collisions == []
    on_left = log[log[:, 3] > 1.0]
    assert len(on_left) and log[-1, 1] > 120.0  # it did pass the obstacle
    # ... only once the fast car was ahead of it
    car_x = -60.0 + 12.0 * on_left[:, 0]
    assert (car_x - 2.4 > on_left[:, 1] + 2.45).all()


def test_pulls_out_into_a_gap_in_flowing_traffic(world_kit):
    k = world_kit
    obstacle = k.actor(1, k.ActorClass.PARKED, 60.0, 0.0, 0.0, 0.0)
    # cars every 80 m at 10 m/s on the same-direction lane: always one within 8 s
    # of the detour stretch, but gaps of 8 s between them
    flow = [k.actor(10 + i, k.ActorClass.VEHICLE, -400.0 + 80.0 * i, 3.5, 0.0, 10.0)
            for i in range(12)]
    w = k.ScriptedWorld(k.straight(), actors=[obstacle, *flow])
    w.run(_agent(k.TwoLaneMap(opposite=False)), 25.0)
    log = _log(w)
    assert w.collisions == []
    assert log[-1, 1] > 100.0  # got past the obstacle in a gap, long before the flow ended


@pytest.mark.parametrize("planner", ["expert", "rule-based"])
def test_a_still_car_alone_is_passed_but_a_queue_is_waited_in(world_kit, planner):
    """A vehicle that has stood for 4 s is an obstacle to pass, unless another vehicle
    stands just ahead of it: then it is queued, and pulling out into the oncoming lane
    past a queue only ends head-on with the oncoming traffic."""
    from agents.rule_based import RuleBasedAgent

    k = world_kit
    cls = ExpertAgent if planner == "expert" else RuleBasedAgent

    def run(queue: bool):
        car = k.actor(1, k.ActorClass.VEHICLE, 60.0, 0.0, 0.0, 0.0)
        ahead = [k.actor(2, k.ActorClass.VEHICLE, 67.0, 0.0, 0.0, 0.0)] if queue else []
        w = k.ScriptedWorld(k.straight(), actors=[car, *ahead])
        w.run(_agent(k.TwoLaneMap(opposite=True), cls), 30.0)
        return w, _log(w)

    w, log = run(queue=False)
    assert w.collisions == [] and log[:, 3].max() > 3.0 and log[-1, 1] > 100.0  # passed
    w, log = run(queue=True)  # the car ahead is 2.2 m in front of the first one
    assert w.collisions == [] and np.abs(log[:, 3]).max() < 0.5  # stayed in its lane
    assert w.ego.speed == 0.0 and log[-1, 1] < 60.0 - 2.4 - 2.45


def test_a_car_queued_behind_a_parked_car_is_part_of_the_obstacle(world_kit):
    k = world_kit
    parked = k.actor(1, k.ActorClass.PARKED, 66.0, 0.0, 0.0, 0.0)
    car = k.actor(2, k.ActorClass.VEHICLE, 59.0, 0.0, 0.0, 0.0)  # waits behind it
    w = k.ScriptedWorld(k.straight(), actors=[parked, car])
    w.run(_agent(k.TwoLaneMap(opposite=True)), 30.0)
    log = _log(w)
    assert w.collisions == [] and log[:, 3].max() > 3.0 and log[-1, 1] > 100.0


def test_pull_out_is_given_up_when_the_still_car_drives_off(world_kit):
    """A car that stood 7.5 s (so it counted as static) drives off while the ego pulls
    out: the ego goes back into its lane behind it instead of passing it on the opposite
    lane (where it met the oncoming queue head-on in town05-short-like)."""
    k = world_kit
    car = k.actor(1, k.ActorClass.VEHICLE, 60.0, 0.0, 0.0, 6.0, start=7.5)
    w = k.ScriptedWorld(k.straight(), actors=[car])
    w.run(_agent(k.TwoLaneMap(opposite=True)), 25.0)
    log = _log(w)
    assert w.collisions == []
    assert 0.3 < log[:, 3].max() < 1.5  # it had started to pull out ...
    late = log[log[:, 0] > 10.0]
    assert np.abs(late[:, 3]).max() < 0.2  # ... and follows in its lane
    assert late[-1, 2] == pytest.approx(6.0, abs=0.3)
