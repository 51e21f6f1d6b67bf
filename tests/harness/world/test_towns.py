"""Town-set invariants: junction movements, signal groups, elements, determinism."""

import hashlib
import math
import subprocess
import sys
from collections import deque

import numpy as np
import pytest

from harness.world.collisions import Box, LayoutIndex
from harness.world.config import EgoParams
from harness.world.geometry import (
    obb_corners,
    point_in_polygon,
    polylines_intersect,
    wrap_angle,
)
from harness.world.layout import JunctionControl, MarkingKind
from harness.world.towns import TOWN_NAMES, get_town
from harness.world.towns.catalog import RECIPES


def movements(m, approach):
    """[(exit lane, heading change, centre-line points)] of every way through the
    junction that follows ``approach`` (depth-first over its lanes; rings allowed)."""
    out = []
    jid = m.junction_of_lane(m.successors(approach)[0])
    a = m.lane(approach)
    stack = [(s, (s,)) for s in m.successors(approach)]
    while stack:
        lane, path = stack.pop()
        for nxt in m.successors(lane):
            if m.junction_of_lane(nxt) == jid:
                if nxt not in path:
                    stack.append((nxt, path + (nxt,)))
                continue
            pts = np.concatenate([[m.lane(li).position(s, 0.0) for s in
                                   np.linspace(0, m.lane(li).length, 12)] for li in path])
            dh = wrap_angle(m.lane(nxt).heading_at(0.0) - a.heading_at(a.length))
            out.append((nxt, dh, pts))
    return out


def approaches(m, junction_id):
    return [li for li in m.lane_indices if m.junction_of_lane(li) is None and any(
        m.junction_of_lane(s) == junction_id for s in m.successors(li))]


def kind(dh):
    return "S" if abs(dh) < math.radians(30) else "L" if dh > 0 else "R"


def arm_of(node: str) -> str:
    """Arm name of a junction mouth node ``J:ARM:in`` / ``J:ARM:out``."""
    return node.split(":")[1]


def regular(m, apps) -> bool:
    """All approaches at multiples of 90 deg (a plain grid junction)."""
    hs = [m.lane(a).heading_at(m.lane(a).length) for a in apps]
    return all(abs(wrap_angle(4 * h)) < math.radians(12) for h in hs)


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_every_junction_connects_every_arm(name):
    """From every approach, every other arm with out-lanes is reached (roundabouts
    may also return to their own arm); plain 4-way junctions give L, S and R and
    plain T junctions two of them; highway merges / diverges never turn > 60 deg."""
    m = get_town(name)
    n4 = n3 = 0
    for j in m.junctions:
        exits = {}  # per approach road: movements of all its lanes
        for app in approaches(m, j.id):
            exits.setdefault(app[:2], []).extend(movements(m, app))
        in_arms = {arm_of(a[1]) for a in exits}
        out_arms = {arm_of(e[0][0]) for mv in exits.values() for e in mv}
        highway = in_arms != out_arms and j.control == JunctionControl.UNCONTROLLED and not any(
            c.junction_id == j.id for c in m.crosswalks)
        if highway:  # merge / diverge: only the movements that keep to one carriageway
            assert all(abs(dh) <= math.radians(60) + 1e-6
                       for mv in exits.values() for _, dh, _ in mv)
            assert all(mv for mv in exits.values())
            continue
        for app, mv in exits.items():
            reached = {arm_of(e[0]) for e, _, _ in mv}
            assert out_arms - {arm_of(app[1])} <= reached, (name, j.id, app, reached)
        if in_arms != out_arms:  # one-way ramp arms at a surface junction
            continue
        if not regular(m, [app + (0,) for app in exits]):
            continue
        k = len(in_arms)
        n4 += k == 4
        n3 += k == 3
        for app, mv in exits.items():
            kinds = {kind(dh) for e, dh, _ in mv if arm_of(e[0]) != arm_of(app[1])}
            assert len(kinds) == k - 1, (name, j.id, app, kinds)
    assert n4 >= 1 and n3 >= 1, (name, n4, n3)


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_light_groups_never_green_for_crossing_movements(name):
    """Only opposite approaches share a group, and their paths cross only where one
    of them turns left (permissive left, see harness/world/towns/furniture.py)."""
    m = get_town(name)
    for j in m.junctions:
        if j.control != JunctionControl.SIGNAL:
            continue
        lights = [t for t in m.traffic_lights if t.junction_id == j.id]
        assert {t.group for t in lights} == set(range(j.n_groups)) and j.n_groups >= 2
        by_group = {}
        for t in lights:
            for sl in t.stop_lines:
                by_group.setdefault(t.group, []).append((sl.lane_index, t.yaw))
        for group, apps in by_group.items():
            for i, (a, yaw_a) in enumerate(apps):
                for b, yaw_b in apps[i + 1:]:
                    if a[:2] == b[:2]:
                        continue  # lanes of one approach
                    assert abs(wrap_angle(yaw_a - yaw_b)) > math.radians(150)
                    for _, dha, pa in movements(m, a):
                        for _, dhb, pb in movements(m, b):
                            if polylines_intersect(pa, pb):
                                assert dha > math.radians(30) or dhb > math.radians(30), (
                                    name, j.id, group, a, b)
        for cw in m.crosswalks:
            if cw.junction_id == j.id:
                assert cw.light_group in range(j.n_groups)


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_lane_graph_strongly_connected(name):
    """Every lane reaches every other one by following lanes and changing lanes."""
    m = get_town(name)

    def fwd(li):
        return [*m.successors(li), *(n for n in (m.left_neighbour(li), m.right_neighbour(li))
                                     if n is not None)]

    def bwd(li):
        return [*m.predecessors(li), *(n for n in (m.left_neighbour(li), m.right_neighbour(li))
                                       if n is not None)]

    def reach(nbrs):
        seen, q = {m.lane_indices[0]}, deque([m.lane_indices[0]])
        while q:
            for v in nbrs(q.popleft()):
                if v not in seen:
                    seen.add(v)
                    q.append(v)
        return seen

    assert len(reach(fwd)) == len(m.lane_indices)
    assert len(reach(bwd)) == len(m.lane_indices)


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_town_has_every_element(name):
    m = get_town(name)
    L = m.layers
    assert m.traffic_lights and m.stop_signs and m.crosswalks
    assert len(m.parking_spots) >= 20 and len(m.spawn_points) >= 300
    assert L.unavailable and L.sidewalks and L.buildings and L.stop_lines
    assert all(s.height == pytest.approx(0.15) for s in L.sidewalks)
    assert any(mk.kind == MarkingKind.DOUBLE_SOLID and mk.yellow for mk in L.markings)
    assert any(mk.kind == MarkingKind.DASHED for mk in L.markings) or name in (
        "town01", "town02", "town07")
    limits = {round(m.speed_limit(li), 3) for li in m.lane_indices}
    assert len(limits) >= 2 and all(3.0 < v < 40.0 for v in limits)
    for sl in L.stop_lines:
        rec = m.control_for_lane(sl.lane_index)
        assert rec is not None and sl in rec.stop_lines
        assert 0.0 < sl.s < m.lane(sl.lane_index).length
    x0, y0, x1, y1 = L.bounds
    assert max(x1 - x0, y1 - y0) >= 500.0


@pytest.mark.parametrize("name", TOWN_NAMES)
def test_spawns_parking_sidewalks(name):
    m = get_town(name)
    by_lane = {}
    for x, y, yaw in m.spawn_points:
        q = m.lane_at((x, y), heading=yaw)
        assert q.on_lane and abs(q.lateral) < 1e-6 and m.in_junction((x, y)) is None
        assert m.junction_of_lane(q.lane_index) is None
        by_lane.setdefault(q.lane_index, []).append(q.s)
    for ss in by_lane.values():
        assert np.all(np.diff(sorted(ss)) >= 10.0 - 1e-6)
    for x, y, yaw in m.parking_spots:
        q = m.lane_at((x, y), heading=yaw)
        # beside the outer lane: centre 3 m right of the lane centre (1.75 + 1.25)
        assert q.lateral == pytest.approx(-3.0) and not m.is_drivable((x, y))
        for corner in obb_corners(x, y, yaw, 5.0, 2.0):  # a parked car stays off the lanes
            assert not m.is_drivable(corner)
    for rec in m.traffic_lights + m.stop_signs:  # poles stand beside the road
        assert not m.is_drivable(rec.position[:2])
    g = m.sidewalk_graph
    assert g.edges.shape[1] == 2 and g.edge_crosswalk.shape == (len(g.edges),)
    assert set(g.edge_crosswalk[g.edge_crosswalk >= 0].tolist()) == set(range(len(m.crosswalks)))
    for node in g.nodes:
        assert not m.is_drivable(node)
    for (a, b), cw in zip(g.edges, g.edge_crosswalk):
        for u in (0.1, 0.3, 0.5, 0.7, 0.9):
            p = g.nodes[a] + u * (g.nodes[b] - g.nodes[a])
            if cw < 0:  # sidewalk edges never cut across the carriageway
                assert not m.is_drivable(p)
            else:  # crossings stay on their crosswalk
                assert point_in_polygon(p, m.crosswalks[cw].polygon) or not m.is_drivable(p)
    adj = {i: set() for i in range(len(g.nodes))}
    for a, b in g.edges:
        adj[a].add(b)
        adj[b].add(a)
    comps, seen = 0, set()
    for s in range(len(g.nodes)):
        if s in seen:
            continue
        comps += 1
        seen.add(s)
        q = deque([s])
        while q:
            for v in adj[q.popleft()]:
                if v not in seen:
                    seen.add(v)
                    q.append(v)
    assert comps == (2 if name == "town07" else 1)  # town07: two villages, no rural sidewalks


def test_evaluation_town_fits_ten_long_routes():
    """town05 holds >= 10 routes of 1-2 km crossing >= 8 junctions each."""
    m = get_town("town05")
    sp = m.spawn_points
    rng = np.random.default_rng(5)
    good = 0
    for _ in range(40):
        i, j = rng.choice(len(sp), 2, replace=False)
        mid = sp[rng.integers(len(sp))]
        r = m.plan_route([sp[i, :2], mid[:2], sp[j, :2]])
        js = [m.junction_of_lane(li) for li in r.lane_indices]
        crossings = sum(1 for a, b in zip(js, js[1:]) if b is not None and a != b)
        good += 1000.0 <= r.length_m <= 2000.0 and crossings >= 8
        if good >= 10:
            break
    assert good >= 10


def test_town_build_is_deterministic_in_process():
    for name in ("town01", "town03"):
        a, b = RECIPES[name](), RECIPES[name]()
        assert a.lane_indices == b.lane_indices
        assert np.array_equal(a.spawn_points, b.spawn_points)
        assert np.array_equal(a.parking_spots, b.parking_spots)
        for x, y in zip(a.layers.buildings, b.layers.buildings):
            assert np.array_equal(x.polygon, y.polygon) and x.height == y.height
    assert get_town("town01") is get_town("town01")


def _digest(m) -> str:
    h = hashlib.sha256()
    for arr in (m.spawn_points, m.parking_spots, m.sidewalk_graph.nodes):
        h.update(np.ascontiguousarray(arr).tobytes())
    for b in m.layers.buildings:
        h.update(b.polygon.tobytes())
    h.update(repr(m.lane_indices).encode())
    return h.hexdigest()


def test_town_build_is_deterministic_across_processes():
    src = (
        "import hashlib, numpy as np\n"
        "from harness.world.towns import get_town\n"
        "m = get_town('town05')\n"
        "h = hashlib.sha256()\n"
        "for arr in (m.spawn_points, m.parking_spots, m.sidewalk_graph.nodes):\n"
        "    h.update(np.ascontiguousarray(arr).tobytes())\n"
        "for b in m.layers.buildings:\n"
        "    h.update(b.polygon.tobytes())\n"
        "h.update(repr(m.lane_indices).encode())\n"
        "print(h.hexdigest())\n")
    out = subprocess.run([sys.executable, "-c", src], capture_output=True, text=True, check=True,
                         env={"PYTHONHASHSEED": "123"})
    assert out.stdout.strip() == _digest(get_town("town05"))


def _layout_contacts_along_lane_centres(name):
    """[(lane, s, layout id)] where a car on the centre of a lane touches layout."""
    m = get_town(name)
    layout = LayoutIndex(m.layers, m.on_lane)
    car = EgoParams()
    bad = []
    for li in m.lane_indices:
        lane = m.lane(li)
        for s in np.arange(0.0, lane.length, 1.0):
            x, y = lane.position(s, 0.0)
            box = Box(float(x), float(y), float(lane.heading_at(s)), car.length, car.width)
            bad += [(li, float(s), lid) for lid, _, _ in layout.contacts(box)]
    return bad


def test_a_car_on_the_roundabout_lanes_touches_no_curb():
    # town03's roundabout exits once ran over the corner aprons (layout collisions at
    # IS 0.65 each for a perfect lane follower).
    assert _layout_contacts_along_lane_centres("town03") == []


@pytest.mark.parametrize("name, lane_index", [("town06", ("Hloop:b2", "Hloop:b3", 0)),
                                              ("town04", ("Hloop:b1", "Hloop:b2", 0))])
def test_the_loop_verge_starts_at_the_edge_of_its_outer_lane(name, lane_index):
    # The highway loops: the verge begins where lane 0 (3.75 m) ends, so the 2.1 m car has
    # 0.825 m to spare each side; a car 0.65 m off the centre reaches it at ~4 deg of yaw
    # (InteractionNet's contacts on routes 23 and 30 of longest6-like, docs/results.md).
    m = get_town(name)
    lane, car = m.lane(lane_index), EgoParams()
    s = 0.5 * lane.length
    layout = LayoutIndex(m.layers, m.on_lane)
    assert lane.width_at(s) == pytest.approx(3.75)

    def touches(lateral, dyaw=0.0):
        x, y = lane.position(s, lateral)
        box = Box(float(x), float(y), float(lane.heading_at(s)) + dyaw, car.length, car.width)
        return bool(layout.contacts(box))

    assert not touches(0.80) and touches(0.85)
    assert not touches(-0.85)  # the other side is the next lane
    assert not touches(0.65, 0.06) and touches(0.65, 0.07) and touches(0.65, -0.07)


@pytest.mark.slow
@pytest.mark.parametrize("name", TOWN_NAMES)
def test_a_car_on_any_lane_centre_touches_no_layout(name):
    assert _layout_contacts_along_lane_centres(name) == []


@pytest.mark.slow
@pytest.mark.parametrize("name", TOWN_NAMES)
def test_every_town_is_deterministic(name):
    assert _digest(RECIPES[name]()) == _digest(RECIPES[name]())


def test_town_names_and_unknown():
    assert TOWN_NAMES == tuple(f"town{k:02d}" for k in range(1, 11))
    with pytest.raises(KeyError, match="known towns"):
        get_town("nowhere")
