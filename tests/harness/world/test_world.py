"""World: determinism (reused and fresh process), isolation between worlds, collision
classification through the world, the scenario hook and the state snapshot."""

import hashlib
import importlib.util
import math
import pathlib
import subprocess
import sys
from dataclasses import replace

import numpy as np

from harness.world.collisions import SIDEWALK_ID
from harness.world.config import DEFAULT, EMPTY
from harness.world.control import VehicleControl
from harness.world.state import ActorClass
from harness.world.world import World
from metrics.records import ActorKind

_spec = importlib.util.spec_from_file_location(
    "scene_helpers", pathlib.Path(__file__).with_name("scene_helpers.py"))
scene = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene)

TICKS = 1000
ROUTE = scene.short_route("town01", 0, 120.0, traffic_density=0.3, pedestrian_density=0.3)


def control(i):
    """The ego's control at tick ``i``: 5 s of throttle, 5 s of braking, ..."""
    on = (i // 100) % 2 == 0
    return VehicleControl(throttle=0.3 if on else 0.0, brake=0.0 if on else 0.6)


def state_digest(st):
    """sha256 of actor ids and poses and the ego pose."""
    a = st.actors
    h = hashlib.sha256()
    for arr in (a.id, a.x, a.y, a.yaw, np.array([st.ego.x, st.ego.y, st.ego.yaw])):
        h.update(np.ascontiguousarray(arr).tobytes())
    return h.hexdigest()


def digest(world, route, seed, ticks):
    """(digest after ``ticks`` ticks, number of actors)."""
    world.reset(route, seed)
    for i in range(ticks):
        st = world.step(control(i))
    return state_digest(st), len(st.actors)


FRESH_PROCESS = """
import importlib.util, sys
from harness.world.world import World
s = importlib.util.spec_from_file_location("tw", sys.argv[1])
tw = importlib.util.module_from_spec(s)
s.loader.exec_module(tw)
print(tw.digest(World(), tw.ROUTE, 7, tw.TICKS)[0])
"""


def test_same_seed_same_trajectory_reused_world_and_fresh_process():
    world = World(DEFAULT)
    first, n = digest(world, ROUTE, 7, TICKS)
    again, _ = digest(world, ROUTE, 7, TICKS)
    other, _ = digest(world, ROUTE, 8, TICKS)
    assert n > 20 and first == again and first != other
    out = subprocess.run([sys.executable, "-c", FRESH_PROCESS, __file__], capture_output=True,
                         text=True, check=True, timeout=300)
    assert out.stdout.strip().splitlines()[-1] == first


def test_two_worlds_and_highway_env_class_mutation_do_not_interfere():
    from highway_env.vehicle.behavior import IDMVehicle

    alone, _ = digest(World(DEFAULT), ROUTE, 3, 300)
    saved = {k: getattr(IDMVehicle, k) for k in ("DISTANCE_WANTED", "COMFORT_ACC_MAX",
                                                  "COMFORT_ACC_MIN", "TIME_WANTED")}
    try:
        # what highway-env's IntersectionEnv does to every IDMVehicle of the process
        IDMVehicle.DISTANCE_WANTED, IDMVehicle.COMFORT_ACC_MAX = 7.0, 6.0
        IDMVehicle.COMFORT_ACC_MIN, IDMVehicle.TIME_WANTED = -3.0, 0.5
        a, b = World(DEFAULT), World(replace(DEFAULT, driver=replace(
            DEFAULT.driver, jam_distance=4.0, time_headway=2.2)))
        a.reset(ROUTE, 3)
        b.reset(replace(ROUTE, town="town01"), 3)
        for i in range(300):
            sa = a.step(control(i))
            sb = b.step(control(i))
        assert state_digest(sa) == alone
        assert not np.array_equal(sb.actors.x, sa.actors.x)
    finally:
        for k, v in saved.items():
            setattr(IDMVehicle, k, v)


def _drive_into(world, ticks=120):
    found = []
    for _ in range(ticks):
        found.extend(world.step(VehicleControl(throttle=0.7)).collisions)
    return found


def _ahead(world, k):
    """(lane, s) of dense-route point k."""
    p = world.route.points[k]
    q = world.map.lane_at(p, float(world.route.yaw[k]))
    return q.lane_index, q.s, p


def test_ego_collisions_are_classified_vehicle_pedestrian_layout():
    world = World(EMPTY)
    route = scene.short_route("town01", 0, 60.0)
    world.reset(route, 0)
    li, s, _ = _ahead(world, 15)
    vid = world.spawn_scripted_vehicle(li, s, 0.0, target_speed=0.0)
    hits = _drive_into(world)
    assert hits and hits[0].other_kind is ActorKind.VEHICLE and hits[0].other_id == vid
    assert math.dist(hits[0].location[:2], world.route.points[12]) < 4.0

    world.reset(route, 0)
    p = world.route.points[12]
    pid = world.spawn_scripted_pedestrian(np.array([p, p]), 0.0)
    hits = _drive_into(world)
    assert [(c.other_kind, c.other_id) for c in hits][:1] == [(ActorKind.PEDESTRIAN, pid)]

    world.reset(route, 0)
    oid = world.spawn_static_obstacle(p[0], p[1], float(world.route.yaw[12]), 4.0, 2.0)
    hits = _drive_into(world)
    assert [(c.other_kind, c.other_id) for c in hits][:1] == [(ActorKind.LAYOUT, oid)]
    assert world.ego.speed < 1.0  # a solid obstacle stops the car


def test_parked_car_and_curb_are_layout():
    world = World(replace(EMPTY, parked_fraction=1.0))
    world.reset(scene.short_route("town01", 0, 60.0), 0)
    pk = world.traffic.parked
    x, y, yaw = float(pk.x[0]), float(pk.y[0]), float(pk.yaw[0])
    world.ego.x, world.ego.y, world.ego.yaw = x - 8.0 * math.cos(yaw), y - 8.0 * math.sin(yaw), yaw
    hits = _drive_into(world)
    assert hits[0].other_kind is ActorKind.LAYOUT and hits[0].other_id == int(pk.id[0])

    world = World(EMPTY)
    world.reset(scene.short_route("town01", 0, 60.0), 0)
    walk = world.map.layers.sidewalks[0].polygon
    c = walk.mean(axis=0)
    q = world.map.lane_at(c)
    start = world.map.lane(q.lane_index).position(q.s, 0.0)
    world.ego.x, world.ego.y = float(start[0]), float(start[1])
    world.ego.yaw = math.atan2(c[1] - start[1], c[0] - start[0])
    hits = _drive_into(world)
    assert hits and hits[0].other_kind is ActorKind.LAYOUT
    assert hits[0].other_id >= SIDEWALK_ID


class _Counter:
    def __init__(self):
        self.ticks, self.spawned = 0, None

    def on_tick(self, world):
        self.ticks += 1
        if self.spawned is None and world.t >= 1.0:
            p = world.route.points[30]
            self.spawned = world.spawn_static_obstacle(p[0], p[1], 0.0, 4.0, 2.0)


def test_scenario_hook_and_state_snapshot():
    world = World(DEFAULT)
    st = world.reset(ROUTE, 1)
    sc = _Counter()
    world.add_scenario(sc)
    for _ in range(40):
        st = world.step(VehicleControl(brake=1.0))
    assert sc.ticks == 40 and st.frame == 40 and st.t == 40 * DEFAULT.dt
    a = st.actors
    n = len(a)
    assert all(getattr(a, f).shape == (n,) for f in ("id", "cls", "x", "y", "z", "yaw", "speed",
                                                     "vx", "vy", "length", "width", "height"))
    assert len(set(a.id.tolist())) == n and 0 not in a.id
    k = int(np.flatnonzero(a.id == sc.spawned)[0])
    assert a.cls[k] == ActorClass.PARKED
    assert {ActorClass.VEHICLE, ActorClass.PEDESTRIAN} <= {ActorClass(c) for c in a.cls}
    assert set(st.lights) == {lt.id for lt in world.map.traffic_lights}
    assert np.allclose(a.z, a.height / 2)
    assert st.ego.lane_index is not None and st.town == "town01"
