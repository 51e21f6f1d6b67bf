"""Junction reservations: FCFS over conflicting connectors; all-way stop order in a town."""

import importlib.util
import pathlib

import numpy as np

from harness.world.control import VehicleControl
from harness.world.junctions import JunctionManager, Request
from harness.world.layout import JunctionControl
from harness.world.world import _static_for

_spec = importlib.util.spec_from_file_location(
    "scene_helpers", pathlib.Path(__file__).with_name("scene_helpers.py"))
scene = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(scene)

BRAKE = VehicleControl(brake=1.0)

A, B, C, D = ("a", "j", 0), ("b", "j", 0), ("c", "j", 0), ("d", "j", 0)


class _Graph:
    """A -- B conflict, B -- C conflict, A and C do not, D conflicts with nobody."""

    _conf = {A: {B}, B: {A, C}, C: {B}, D: set()}

    def conflicts(self, c):
        return frozenset(self._conf[c])


def _req(vid, conn, t, exit_ok=True):
    return Request(vid, (conn,), (t, vid), exit_ok)


def test_conflicting_requests_go_first_come_first_served():
    jm = JunctionManager(_Graph())
    jm.request(_req(2, B, 1.0))
    jm.request(_req(1, A, 0.5))
    assert jm.grant() == {1}
    assert jm.holder_of(1) == (A,) and jm.holder_of(2) is None
    # while 1 holds A, B stays blocked; C conflicts with waiting B (earlier) -> waits too
    jm.request(_req(2, B, 1.0))
    jm.request(_req(3, C, 2.0))
    assert jm.grant() == set()
    jm.release(1)
    jm.request(_req(2, B, 1.0))
    jm.request(_req(3, C, 2.0))
    assert jm.grant() == {2}


def test_non_conflicting_and_same_connector_go_together():
    jm = JunctionManager(_Graph())
    for vid, conn in ((1, A), (2, C), (3, D), (4, A)):
        jm.request(_req(vid, conn, float(vid)))
    assert jm.grant() == {1, 2, 3, 4}
    assert jm.holders(A) == (1, 4)


def test_waiting_for_exit_room_holds_nobody_up():
    jm = JunctionManager(_Graph())
    jm.request(_req(1, A, 0.0, exit_ok=False))
    jm.request(_req(2, B, 1.0))
    assert jm.grant() == {2}


def test_pseudo_holds_block_conflicts():
    jm = JunctionManager(_Graph())
    jm.set_pseudo_holds(0, [B])
    jm.request(_req(1, A, 0.0))
    jm.request(_req(2, D, 0.0))
    assert jm.grant() == {2}


def _stop_junction():
    town, jid = scene.find_junction("stop", n_arms=4)
    center = next(j.center for j in scene.get_town(town).junctions if j.id == jid)
    return scene.empty_world(town, center), jid


def test_town_connectors_conflict_geometrically():
    world, jid = _stop_junction()
    lanes = scene.approach_lanes(world, jid)
    straights = [scene.straight_connector(world, li) for li in lanes]
    g = world.graph
    heading = [float(g.info(c).lane.heading_at(0.0)) for c in straights]
    for i, ci in enumerate(straights):
        for k, ck in enumerate(straights):
            if i >= k:
                continue
            crossing = abs(np.cos(heading[i] - heading[k])) < 0.5
            assert (ck in g.conflicts(ci)) == crossing, (ci, ck)
    assert all(ci not in g.conflicts(ci) for ci in straights)


def test_all_way_stop_first_come_first_served_after_full_stops():
    world, jid = _stop_junction()
    lanes = scene.approach_lanes(world, jid)
    g = world.graph
    ids = []
    for k, li in enumerate(lanes):  # arrival order = k: 25, 40, 55, 70 m before the line
        info = g.info(li)
        s = info.entry_s - 25.0 - 15.0 * k
        ids.append(world.spawn_scripted_vehicle(li, s, 6.0,
                                                route=[li, scene.straight_connector(world, li)]))
    entered, min_speed_before = {}, {vid: 1e9 for vid in ids}
    for _ in range(int(90 / world.config.dt)):
        world.step(BRAKE)
        for vid in ids:
            if vid in entered:
                continue
            v = world.vehicle(vid)
            if g.junction_of(v.lane_index) is not None:
                entered[vid] = world.t
            elif g.info(v.lane_index).entry_s - v.s - 0.5 * v.LENGTH < 4.0:
                min_speed_before[vid] = min(min_speed_before[vid], v.speed)
        if len(entered) == len(ids):
            break
    assert len(entered) == len(ids)
    order = sorted(ids, key=lambda vid: entered[vid])
    assert order == ids
    assert all(min_speed_before[vid] < 0.1 for vid in ids)  # every car stopped fully
    stops = [world.vehicle(vid)._stop_done_t for vid in ids]
    assert stops == sorted(stops)


def test_a_path_reservation_shrinks_behind_the_car():
    jm = JunctionManager(_Graph())
    jm.request(Request(1, (B, D), (0.0, 1), True))
    assert jm.grant() == {1}
    jm.request(_req(2, A, 1.0))
    assert jm.grant() == set()  # A conflicts with B, still ahead of car 1
    jm.occupy(1, (D,))  # car 1 drove past B
    jm.request(_req(2, A, 1.0))
    assert jm.grant() == {2} and jm.holders(B) == ()


def _crossing_moves():
    """(world, (lane, connector), (lane, connector)): two conflicting movements from
    different approaches of an unsignalised (non-roundabout) junction."""
    for town in scene.TOWN_NAMES:
        m = scene.get_town(town)
        g = _static_for(m)[0]
        for j in m.junctions:
            if j.control is not JunctionControl.UNCONTROLLED:
                continue
            arms = [li for li in scene._arms(m, j.id)
                    if m.lane(li).length >= 60.0 and m.control_for_lane(li) is None]
            moves = [(li, c) for li in arms for c in g.info(li).successors]
            pair = next(((p, q) for p in moves for q in moves
                         if p[0][:2] != q[0][:2] and q[1] in g.conflicts(p[1])), None)
            if pair is not None:
                return scene.empty_world(town, j.center), pair[0], pair[1]
    raise LookupError("no unsignalised crossing")


def test_unsignalised_junction_cars_yield_and_never_meet():
    world, a, b = _crossing_moves()
    g = world.graph
    cars = [world.vehicle(world.spawn_scripted_vehicle(
        li, g.info(li).entry_s - 30.0 - 2.5 * k, 7.0, route=list(path)))
        for k, (li, path) in enumerate(((a[0], a), (b[0], b)))]
    entered, min_d = {}, 1e9
    for _ in range(int(40 / world.config.dt)):
        world.step(BRAKE)
        for v in cars:
            if v.id not in entered and g.junction_of(v.lane_index) is not None:
                entered[v.id] = world.t
        min_d = min(min_d, float(np.hypot(*(cars[0].position - cars[1].position))))
    assert len(entered) == 2 and world.traffic.crashes == []
    first, second = sorted(cars, key=lambda v: entered[v.id])
    assert first is cars[0]  # it arrived first
    assert entered[second.id] - entered[first.id] > 1.0 and min_d > 3.0
