"""Pedestrians: crossing with a car yielding, waiting for the signal, walking the graph."""

import importlib.util
import pathlib

import numpy as np

from harness.world.control import VehicleControl
from harness.world.layout import JunctionControl, LightState
from harness.world.pedestrians import WalkState
from harness.world.world import _static_for

_spec = importlib.util.spec_from_file_location(
    "scene_helpers", pathlib.Path(__file__).with_name("scene_helpers.py"))
scene = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene)

BRAKE = VehicleControl(brake=1.0)


def _crosswalk_lane():
    """(world, lane, (cw id, s0, s1), crosswalk edge): an unsignalised crosswalk at an
    uncontrolled junction, more than 50 m along a straight lane."""
    for town in scene.TOWN_NAMES:
        m = scene.get_town(town)
        graph = _static_for(m)[0]
        cws = {c.id: c for c in m.crosswalks}
        edge_cw = np.asarray(m.sidewalk_graph.edge_crosswalk)
        controls = {j.id: j.control for j in m.junctions}
        for li in m.lane_indices:
            if m.junction_of_lane(li) is not None or m.control_for_lane(li) is not None:
                continue
            info = graph.info(li)
            if info.curvature > 1e-6:
                continue
            for cw_id, s0, s1 in info.crosswalks:
                cw = cws[cw_id]
                if (cw.light_group is None and s0 > 50.0 and (edge_cw == cw_id).any()
                        and controls[cw.junction_id] is JunctionControl.UNCONTROLLED):
                    world = scene.empty_world(town, tuple(cw.polygon.mean(axis=0)))
                    return world, li, (cw_id, s0, s1), int(np.flatnonzero(edge_cw == cw_id)[0])
    raise LookupError("no unsignalised crosswalk on a straight lane")


def _signalised_crosswalk():
    """(world, crosswalk record, its sidewalk edge)."""
    for town in scene.TOWN_NAMES:
        m = scene.get_town(town)
        edge_cw = np.asarray(m.sidewalk_graph.edge_crosswalk)
        for cw in m.crosswalks:
            if cw.light_group is not None and (edge_cw == cw.id).any():
                world = scene.empty_world(town, tuple(cw.polygon.mean(axis=0)))
                return world, cw, int(np.flatnonzero(edge_cw == cw.id)[0])
    raise LookupError("no signalised crosswalk")


def _waiting_walker(world, edge):
    pm = world.pedestrians
    p = pm.spawn_on_edge(world._alloc(), edge, 1.4, 0.5, 1.8)
    p.edge, p.forward, p.u, p.state = edge, True, 0.0, WalkState.WAITING
    p.scripted = True  # far from the ego: keep it out of the despawn logic
    pm._place(p)
    return p


def test_car_yields_to_a_crossing_pedestrian():
    world, li, (cw, s0, s1), edge = _crosswalk_lane()
    car = world.vehicle(world.spawn_scripted_vehicle(li, s0 - 45.0, 8.0))
    ped = _waiting_walker(world, edge)
    half = 0.5 * car.LENGTH
    crossed, stopped_before, min_gap = False, False, 1e9
    for _ in range(int(40 / world.config.dt)):
        world.step(BRAKE)
        crossing = ped.state is WalkState.CROSSING
        crossed |= crossing
        if car.lane_index == li:
            front = car.s + half
            if crossing and car.speed < 0.1 and front <= s0 + 0.1:
                stopped_before = True
            if crossing:
                assert front <= s0 + 0.5  # never drives onto an occupied crosswalk
        min_gap = min(min_gap, float(np.hypot(car.position[0] - ped.x, car.position[1] - ped.y)))
    assert crossed and stopped_before
    assert world.traffic.crashes == [] and min_gap > half
    assert car.lane_index != li or car.s - half > s1  # went on once the crosswalk was free


def test_walker_waits_for_its_signal():
    world, rec, edge = _signalised_crosswalk()
    world.signals.force_group(rec.junction_id, rec.light_group, LightState.RED)
    ped = _waiting_walker(world, edge)
    for _ in range(100):
        world.step(BRAKE)
    assert ped.state is WalkState.WAITING and ped.speed == 0.0
    world.signals.force_group(rec.junction_id, rec.light_group, LightState.GREEN)
    for _ in range(5):
        world.step(BRAKE)
    assert ped.state is WalkState.CROSSING and ped.speed > 1.0
    assert rec.id in world.pedestrians.occupied_crosswalks()


def test_walkers_stay_on_the_sidewalk_graph():
    world, *_ = _crosswalk_lane()
    pm = world.pedestrians
    walkers = [pm.spawn_on_edge(world._alloc(), int(e), 1.4, 0.5, 1.8)
               for e in pm.walkable_edges(world.ego.x, world.ego.y, 0.0, 60.0)[:20]]
    for _ in range(400):
        world.step(BRAKE)
    a, b = pm.nodes[pm.edges[:, 0]], pm.nodes[pm.edges[:, 1]]
    for p in walkers:
        q = np.array([p.x, p.y])
        t = np.clip(((q - a) * (b - a)).sum(1) / np.maximum(((b - a) ** 2).sum(1), 1e-9), 0, 1)
        assert float(np.min(np.linalg.norm(a + t[:, None] * (b - a) - q, axis=1))) < 1e-6
        assert p.speed in (0.0, p.walk_speed)
