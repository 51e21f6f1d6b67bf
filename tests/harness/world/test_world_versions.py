"""World versions: in v2 the ego merges only from lanes its route takes (the J40 deadlock),
and no car is spawned between a car holding its junction path and the line (the J52 one);
in v3 the ego is on every lane its oriented box overlaps, so a car stops for it there."""

from dataclasses import replace

import numpy as np
import pytest

from harness.world.config import EMPTY, WORLD_VERSIONS, WorldConfig, world_tag, world_version
from harness.world.control import VehicleControl
from harness.world.world import World
from routes import load_suite

BRAKE = VehicleControl(brake=1.0)
LEFT = ("J40:N:in", "J40:E:out", 0)  # the ego's route: a left turn from the north arm
RIGHT = ("J40:N:in", "J40:W:out", 0)  # the right turn, which starts where LEFT starts
STRAIGHT = ("J40:E:in", "J40:W:out", 0)  # the crossing car's path, towards RIGHT's exit


def _j40_world(**flags) -> World:
    """An empty world of `longest6-like` route 6 (town02, through J40) with ``flags`` on."""
    route = load_suite("longest6-like").subset(["6"]).routes[0]
    world = World(replace(EMPTY, **flags))
    world.reset(replace(route, traffic_density=0.0, pedestrian_density=0.0), 0)
    return world


def _car_on(world: World, lane, s: float, speed: float):
    """A scripted car at ``s`` m on ``lane`` at ``speed`` m/s, bound for its first
    successor."""
    return world.vehicle(world.spawn_scripted_vehicle(
        lane, s, speed, route=[lane, *world.graph.info(lane).successors[:1]]))


def test_versions_name_their_fix():
    assert world_version(WorldConfig()) == "v1" and world_tag(WorldConfig()) == {}
    assert WORLD_VERSIONS["v1"] == WorldConfig()
    v2 = WORLD_VERSIONS["v2"]
    assert v2.ego_merges_by_route and v2.spawn_clear_of_holders and world_version(v2) == "v2"
    assert world_tag(v2) == {"world": "v2"}
    both = replace(EMPTY, ego_merges_by_route=True, spawn_clear_of_holders=True)
    assert world_version(both) == "v2"  # the density is not the version
    one = replace(EMPTY, spawn_clear_of_holders=True)
    assert world_version(one) == "custom:spawn_clear_of_holders"
    assert world_tag(one) == {"world": "custom:spawn_clear_of_holders"}


def _scene(merges_by_route: bool):
    """The ego stands at the start of its left turn at J40 (town02, where `longest6-like`
    route 6 turns); a car holding the straight crossing drives towards the right turn's
    exit. Returns (world, car)."""
    world = _j40_world(ego_merges_by_route=merges_by_route)
    lane = world.graph.info(LEFT).lane
    x, y = (float(v) for v in lane.position(0.4, 0.0))
    world.ego.x, world.ego.y, world.ego.yaw = x, y, float(lane.heading_at(0.4))
    return world, _car_on(world, STRAIGHT, 2.0, 3.0)


@pytest.mark.parametrize("merges_by_route", [False, True])
def test_a_crossing_car_waits_for_the_ego_only_where_its_route_merges(merges_by_route):
    world, car = _scene(merges_by_route)
    world.step(BRAKE)
    assert LEFT in world.route.lane_indices and RIGHT not in world.route.lane_indices
    assert {RIGHT, LEFT} <= set(world._ego_connectors())  # its box is on both turns
    assert (world.ego.route_merges is not None) == merges_by_route
    x0 = float(car.position[0])
    for _ in range(int(8.0 / world.config.dt)):
        world.step(BRAKE)  # the ego stands, as the expert did waiting for the car
    moved = x0 - float(car.position[0])  # the car drives west (-x)
    if merges_by_route:
        assert moved > 15.0 and world.traffic.crashes == []  # it crossed and left
    else:
        assert moved < 3.0 and car.speed < 0.1  # v1: it waits for the ego's "merge"


def test_off_its_route_the_ego_may_merge_from_anywhere():
    world, _ = _scene(True)
    world.ego.x += 8.0  # 8 m east of its route
    world.step(BRAKE)
    assert world.ego.route_merges is None


def _holder_scene(clear: bool):
    """A car 20 m before the line on an approach lane to J40, granted its path through the
    junction. Returns (world, car, approach lane)."""
    world = _j40_world(spawn_clear_of_holders=clear)
    approach = world.graph.info(STRAIGHT).predecessors[0]
    info = world.graph.info(approach)
    car = world.vehicle(world.spawn_scripted_vehicle(
        approach, info.entry_s - 22.4, 5.0,
        route=[approach, STRAIGHT, *world.graph.info(STRAIGHT).successors[:1]]))
    for _ in range(10):
        world.step(BRAKE)
        if world.traffic.junctions.holder_of(car.id) is not None:
            break
    return world, car, approach


@pytest.mark.parametrize("clear", [False, True])
def test_no_car_spawns_between_a_car_holding_its_path_and_the_line(clear):
    world, car, approach = _holder_scene(clear)
    traffic = world.traffic
    assert traffic.junctions.holder_of(car.id) == (STRAIGHT,)
    s = car.s + 16.0  # far enough ahead for the car to stop behind it comfortably
    assert s < world.graph.info(approach).entry_s
    xy = np.asarray(world.graph.info(approach).lane.position(s, 0.0), dtype=float)
    traffic.rebuild_occupancy([])
    assert traffic._spawn_ok(approach, s, xy, np.zeros((0, 2))) != clear
    # Behind the holder, or past its junction, a spawn stays allowed in both versions.
    behind = car.s - 30.0
    xy_b = np.asarray(world.graph.info(approach).lane.position(behind, 0.0), dtype=float)
    assert traffic._spawn_ok(approach, behind, xy_b, np.zeros((0, 2)))


def _across_scene(oriented: bool, beside: float = 2.8, **flags):
    """The ego stands across a road lane west of J40, its centre ``beside`` m from the
    lane's centre line (2.8: its nose 0.35 m from it); a car comes along the lane at 5 m/s.
    Returns (world, car)."""
    world = _j40_world(oriented_lane_entries=oriented, **flags)
    road = world.graph.info(STRAIGHT).successors[0]
    lane = world.graph.info(road).lane
    heading = float(lane.heading_at(40.0))
    side = np.array([-np.sin(heading), np.cos(heading)])
    x, y = np.asarray(lane.position(40.0, 0.0), dtype=float) + beside * side
    world.ego.x, world.ego.y, world.ego.yaw = float(x), float(y), heading + 0.5 * np.pi
    if flags.get("tm_stuck_removal"):  # a traffic car: the removal spares scenario cars
        return world, world.traffic.spawn_vehicle(
            road, 5.0, 5.0, route=[road, *world.graph.info(road).successors[:1]])
    return world, _car_on(world, road, 5.0, 5.0)


@pytest.mark.parametrize("oriented", [False, True])
def test_a_car_stops_for_an_ego_standing_across_its_lane_only_with_oriented_entries(oriented):
    world, car = _across_scene(oriented)
    hits = []
    for _ in range(int(12.0 / world.config.dt)):
        state = world.step(BRAKE)
        hits += [c for c in state.collisions if c.other_id == car.id]
    gap = 40.0 - car.s - 0.5 * car.LENGTH - 0.5 * world.config.ego.width  # to the ego's side
    if oriented:
        assert hits == [] and car.speed < 0.1 and 0.0 < gap < 6.0  # it waits before the ego
    else:
        assert hits and car.s > 30.0  # v1, v2: the ego is not on its lane, the car drives in


def test_a_car_passes_an_ego_whose_nose_stays_out_of_its_corridor():
    # Nose 1.3 m from the centre line: 0.3 m clear of the car's side (v3's corridor is half
    # a car's width and 0.1 m), so the car drives past, as it must not stop for a box it
    # misses (a stop there made route 1 of longest6-like wait for good at J21).
    world, car = _across_scene(True, beside=1.3 + 0.5 * WorldConfig().ego.length)
    hits = []
    for _ in range(int(12.0 / world.config.dt)):
        state = world.step(BRAKE)
        hits += [c for c in state.collisions if c.other_id == car.id]
    assert hits == [] and car.odometer > 45.0  # it drove on at about 5 m/s


def test_v3_adds_oriented_entries_to_v2():
    v3 = WORLD_VERSIONS["v3"]
    assert world_version(v3) == "v3" and world_tag(v3) == {"world": "v3"}
    assert replace(v3, oriented_lane_entries=False) == WORLD_VERSIONS["v2"]
    assert not WORLD_VERSIONS["v2"].oriented_lane_entries


@pytest.mark.parametrize("removal", [False, True])
def test_v4_removes_a_car_that_waits_for_the_ego_90_s(removal):
    # The standoff v3 leaves (route 1, repetition 2, J22): a car stops for an ego standing
    # across its lane, and the ego waits for it. In v4 the car goes once idle for 90 s, as
    # CARLA's Traffic Manager removes it, though it is 10 m from the ego.
    world, car = _across_scene(True, tm_stuck_removal=True)
    if not removal:
        world.traffic.idle_removal = None  # v3's traffic with the same car
    stopped_at = None
    for _ in range(int(100.0 / world.config.dt)):
        state = world.step(BRAKE)
        assert not [c for c in state.collisions if c.other_id == car.id]
        if stopped_at is None and car.speed <= 0.8:
            stopped_at = world.t
    alive = car in world.traffic.vehicles
    assert stopped_at is not None and stopped_at < 10.0
    if removal:
        ((t, vid),) = world.traffic.idle_removal.removed
        last_moving = stopped_at - world.config.dt  # its idle clock starts there
        assert not alive and vid == car.id and t - last_moving == pytest.approx(90.0)
    else:
        assert alive and car.speed < 0.1


def test_v4_adds_stuck_removal_to_v3():
    v4 = WORLD_VERSIONS["v4"]
    assert world_version(v4) == "v4" and world_tag(v4) == {"world": "v4"}
    assert replace(v4, tm_stuck_removal=False) == WORLD_VERSIONS["v3"]
    assert not any(WORLD_VERSIONS[v].tm_stuck_removal for v in ("v1", "v2", "v3"))
