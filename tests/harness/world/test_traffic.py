"""Traffic: density mapping, the active area (no spawn/despawn in sensor range), parked
cars, crash removal, no reversing, no background crashes in a dense smoke run."""

import importlib.util
import math
import pathlib
from dataclasses import replace

import numpy as np

from harness.world.config import DEFAULT
from harness.world.control import VehicleControl
from harness.world.layout import LightState
from harness.world.world import World

_spec = importlib.util.spec_from_file_location(
    "scene_helpers", pathlib.Path(__file__).with_name("scene_helpers.py"))
scene = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene)

BRAKE = VehicleControl(brake=1.0)


def _world(density, town="town01", seed=0, **cfg):
    world = World(replace(DEFAULT, **cfg))
    world.reset(scene.short_route(town, 0, 60.0, traffic_density=density,
                                  pedestrian_density=density), seed)
    return world


def _spawn_points_in_radius(world):
    sp = np.asarray(world.map.spawn_points)
    d = np.hypot(sp[:, 0] - world.ego.x, sp[:, 1] - world.ego.y)
    return int((d <= world.config.active_radius).sum())


def test_density_maps_to_a_share_of_spawn_points():
    assert len(_world(0.0).traffic.vehicles) == 0
    n_sp = _spawn_points_in_radius(_world(0.0))
    full, half = len(_world(1.0).traffic.vehicles), len(_world(0.5).traffic.vehicles)
    assert 0.5 * n_sp <= full <= n_sp
    assert half <= round(0.5 * n_sp) and abs(half - 0.5 * full) <= 0.2 * full
    assert len(_world(1.0, max_vehicles=10).traffic.vehicles) == 10


def test_active_area_no_reversing_no_crashes_in_dense_traffic():
    """60 s of dense traffic: spawns and despawns only out of sensor range, everything
    within the active radius, speeds >= 0, no background crash."""
    world = _world(1.0, seed=2)
    cfg = world.config
    seen = {v.id for v in world.traffic.vehicles}
    last = {v.id: v.position.copy() for v in world.traffic.vehicles}
    min_speed = 0.0
    for _ in range(int(60 / cfg.dt)):
        world.step(BRAKE)
        now = {v.id: v.position.copy() for v in world.traffic.vehicles}
        ego = world.ego.position
        for vid in set(now) - seen:  # new cars appear only outside the ring's inner radius
            assert math.dist(now[vid], ego) >= cfg.spawn_radius
        for vid in set(last) - set(now):  # cars vanish only outside it
            assert math.dist(last[vid], ego) >= cfg.spawn_radius - 1.0
        for p in now.values():
            assert math.dist(p, ego) <= cfg.active_radius + 15.0
        min_speed = min([min_speed] + [v.speed for v in world.traffic.vehicles])
        seen |= set(now)
        last = now
    assert len(seen) > len(world.traffic.vehicles)  # the population was renewed
    assert min_speed >= 0.0
    assert world.traffic.crashes == []
    assert world.traffic.vehicle_km > 2.0


def test_parked_cars_sit_on_parking_spots_and_are_seeded():
    a, b = _world(0.0, seed=5, parked_fraction=0.5), _world(0.0, seed=5, parked_fraction=0.5)
    spots = np.asarray(a.map.parking_spots)
    pk = a.traffic.parked
    assert 0.3 * len(spots) < len(pk.id) < 0.7 * len(spots)
    for x, y in zip(pk.x, pk.y):
        assert np.min(np.hypot(spots[:, 0] - x, spots[:, 1] - y)) < 1e-9
    assert np.array_equal(pk.x, b.traffic.parked.x)
    assert not np.array_equal(pk.x, _world(0.0, seed=6, parked_fraction=0.5).traffic.parked.x)


def test_crashed_cars_are_removed_out_of_sight():
    world = _world(1.0, seed=1)
    far = max(world.traffic.vehicles, key=lambda v: math.dist(v.position, world.ego.position))
    assert math.dist(far.position, world.ego.position) > world.config.spawn_radius
    far.crashed, far.crash_t = True, 0.0
    for _ in range(int((world.config.crash_removal_s + 1.5) / world.config.dt)):
        world.step(BRAKE)
    assert far.id not in {v.id for v in world.traffic.vehicles}


def test_crash_with_a_red_light_runner_is_classified():
    town, jid = scene.find_junction("signal", n_arms=4)
    center = next(j.center for j in scene.get_town(town).junctions if j.id == jid)
    world = scene.empty_world(town, center)
    g = world.graph
    lanes = scene.approach_lanes(world, jid)
    runner_lane = lanes[0]
    conn = scene.straight_connector(world, runner_lane)
    cross = next(c for c in (scene.straight_connector(world, li) for li in lanes[1:])
                 if c in g.conflicts(conn))  # a straight crossing the runner's path
    lane_a = g.info(conn).lane
    a = np.array([lane_a.position(s, 0.0) for s in np.arange(0, g.info(conn).length, 0.5)])
    lane_b = g.info(cross).lane
    sb = np.arange(0, g.info(cross).length, 0.5)
    b = np.array([lane_b.position(s, 0.0) for s in sb])
    k = int(np.argmin(np.linalg.norm(a[:, None] - b[None], axis=2).min(axis=0)))
    world.spawn_scripted_vehicle(cross, float(sb[k]), 0.0, target_speed=0.0)
    world.signals.force_light(g.info(runner_lane).stop.control_id, LightState.RED)
    rid = world.spawn_scripted_vehicle(runner_lane, g.info(runner_lane).entry_s - 40.0, 8.0,
                                       obey_rules=False, route=[runner_lane, conn])
    for _ in range(int(15 / world.config.dt)):
        world.step(BRAKE)
        if world.traffic.crashes:
            break
    (crash,) = world.traffic.crashes
    assert rid in (crash.a_id, crash.b_id) and crash.red_light_runner
    assert crash.junction_id == jid and not crash.other_is_pedestrian



def test_spawn_points_thinned_along_lanes():
    world = _world(0.0, spawn_spacing=30.0)
    usable = world.traffic.usable_spawn_points()
    all_points = _world(0.0).traffic.usable_spawn_points()
    assert 0 < len(usable) < len(all_points) <= len(world.map.spawn_points)
    by_lane: dict = {}
    for k in usable:
        li, s = world.traffic._spawn_lane_of(int(k))
        by_lane.setdefault(li, []).append(s)
    for ss in by_lane.values():
        assert np.all(np.diff(sorted(ss)) >= 30.0)
    dense = _world(1.0, spawn_spacing=30.0)
    assert len(dense.traffic.vehicles) < len(_world(1.0).traffic.vehicles)
