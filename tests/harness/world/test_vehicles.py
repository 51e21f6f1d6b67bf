"""Background vehicles: stop lines, yellow rule, no reversing, gaps along the lane graph,
parameters on instances (highway-env's class attributes untouched)."""

import importlib.util
import pathlib
from dataclasses import replace

import pytest
from highway_env.vehicle.behavior import IDMVehicle

from harness.world.config import DriverParams
from harness.world.control import VehicleControl
from harness.world.layout import LightState
from harness.world.mobil import idm_accel
from harness.world.occupancy import TickContext

_spec = importlib.util.spec_from_file_location(
    "scene_helpers", pathlib.Path(__file__).with_name("scene_helpers.py"))
scene = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene)

BRAKE = VehicleControl(brake=1.0)
CLASS_ATTRS = ("DISTANCE_WANTED", "TIME_WANTED", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN",
               "DELTA", "POLITENESS", "LENGTH", "WIDTH")


def _signal_scene():
    town, jid = scene.find_junction("signal", n_arms=4)
    center = next(j.center for j in scene.get_town(town).junctions if j.id == jid)
    world = scene.empty_world(town, center)
    li = scene.approach_lanes(world, jid)[0]
    return world, li, world.graph.info(li)


def _run(world, ticks):
    for _ in range(ticks):
        world.step(BRAKE)


def test_idm_free_road_and_standstill_values():
    p = DriverParams()
    assert idm_accel(p, 0.0, 10.0) == pytest.approx(p.comfort_acc_max)
    assert idm_accel(p, 10.0, 10.0) == pytest.approx(0.0)
    # standing 3 m behind a standing car: s* = s0 = 2, a = a_max (1 - (2/3)^2)
    assert idm_accel(p, 0.0, 10.0, 3.0, 0.0) == pytest.approx(p.comfort_acc_max * (1 - 4 / 9))


def test_stops_at_red_light_stop_line():
    world, li, info = _signal_scene()
    world.signals.force_light(info.stop.control_id, LightState.RED)
    vid = world.spawn_scripted_vehicle(li, 5.0, 8.0)
    v = world.vehicle(vid)
    min_speed = 1e9
    for _ in range(int(30 / world.config.dt)):
        world.step(BRAKE)
        min_speed = min(min_speed, v.speed)
    assert v.lane_index == li and v.speed < 0.05
    front_to_line = info.stop.stop_s - (v.s + 0.5 * v.LENGTH)
    assert 0.0 <= front_to_line <= 2.0
    assert min_speed >= 0.0
    world.signals.force_light(info.stop.control_id, LightState.GREEN)
    _run(world, int(10 / world.config.dt))
    assert v.lane_index != li  # drove on through the junction


@pytest.mark.parametrize("d_front, stops", [(40.0, True), (4.0, False)])
def test_yellow_stops_only_when_comfortable(d_front, stops):
    world, li, info = _signal_scene()
    world.signals.force_light(info.stop.control_id, LightState.YELLOW)
    half = 0.5 * world.config.vehicle_length
    vid = world.spawn_scripted_vehicle(li, info.stop.stop_s - d_front - half, 8.0)
    v = world.vehicle(vid)
    _run(world, int(15 / world.config.dt))
    assert (v.lane_index == li) == stops


def test_gap_is_measured_along_the_lane_graph():
    world, li, info = _signal_scene()
    nxt = scene.straight_connector(world, li)
    world.signals.force_light(info.stop.control_id, LightState.GREEN)
    follower = world.vehicle(world.spawn_scripted_vehicle(li, info.length - 20.0, 0.0,
                                                          route=[li, nxt]))
    leader = world.vehicle(world.spawn_scripted_vehicle(nxt, 5.0, 0.0, target_speed=0.0))
    world.traffic.rebuild_occupancy([])
    ctx = TickContext(0.0, 0.05, world.graph, world.traffic.occupancy, world.traffic.junctions,
                      lambda lid: LightState.GREEN, frozenset(), world.map)
    follower.plan(ctx)
    assert follower._leader[0] == pytest.approx(20.0 + 5.0 - leader.LENGTH, abs=0.05)


def test_parameters_live_on_instances_only():
    before = {a: getattr(IDMVehicle, a) for a in CLASS_ATTRS}
    world, li, info = _signal_scene()
    cfg_b = replace(world.config, driver=replace(world.config.driver, jam_distance=5.0,
                                                 time_headway=2.5))
    world_b = scene.empty_world(world.map.name, (0.0, 0.0), config=cfg_b)
    a = world.vehicle(world.spawn_scripted_vehicle(li, 5.0, 5.0))
    b = world_b.vehicle(world_b.spawn_scripted_vehicle(li, 5.0, 5.0))
    _run(world, 20)
    _run(world_b, 20)
    assert a.DISTANCE_WANTED == 2.0 and b.DISTANCE_WANTED == 5.0
    assert "DISTANCE_WANTED" in vars(a) and "DISTANCE_WANTED" in vars(b)
    assert {k: getattr(IDMVehicle, k) for k in CLASS_ATTRS} == before
