"""Town-set invariants: junction movements, signal groups, determinism, placements."""

import math
from collections import deque

import numpy as np
import pytest

from harness.world.geometry import polylines_intersect, wrap_angle
from harness.world.layout import JunctionControl
from harness.world.towns import TOWN_NAMES, get_town
from harness.world.towns.catalog import RECIPES

FAST = ("town01",)


def movements(m, approach):
    """[(exit lane, heading change, centre-line points)] through the junction after approach."""
    out = []
    for first in m.successors(approach):
        path, lane = [first], first
        while m.junction_of_lane(m.successors(lane)[0]) is not None:
            lane = m.successors(lane)[0]
            path.append(lane)
        exit_lane = m.successors(lane)[0]
        pts = np.concatenate([[m.lane(li).position(s, 0.0) for s in
                               np.linspace(0, m.lane(li).length, 12)] for li in path])
        a = m.lane(approach)
        e = m.lane(exit_lane)
        dh = wrap_angle(e.heading_at(0.0) - a.heading_at(a.length))
        out.append((exit_lane, dh, pts))
    return out


def approaches(m, junction_id):
    return [li for li in m.lane_indices if m.junction_of_lane(li) is None and any(
        m.junction_of_lane(s) == junction_id for s in m.successors(li))]


@pytest.mark.parametrize("name", FAST)
def test_every_junction_has_left_right_straight(name):
    m = get_town(name)
    for j in m.junctions:
        apps = approaches(m, j.id)
        arms = {a[1] for a in apps}
        assert len(arms) >= 3, f"junction {j.id} has {len(arms)} approaches"
        for app in apps:
            kinds = set()
            for _, dh, _ in movements(m, app):
                kinds.add("S" if abs(dh) < math.radians(30) else "L" if dh > 0 else "R")
            if len(arms) == 4:
                assert kinds == {"L", "S", "R"}, (j.id, app, kinds)
            else:  # T: every approach has two of the three, the stem left + right
                assert len(kinds) == 2, (j.id, app, kinds)


@pytest.mark.parametrize("name", FAST)
def test_light_groups_never_green_for_crossing_movements(name):
    m = get_town(name)
    for j in m.junctions:
        if j.control != JunctionControl.SIGNAL:
            continue
        lights = [t for t in m.traffic_lights if t.junction_id == j.id]
        assert {t.group for t in lights} == set(range(j.n_groups))
        by_group = {}
        for t in lights:
            for sl in t.stop_lines:
                by_group.setdefault(t.group, []).append((sl.lane_index, t.yaw))
        for group, apps in by_group.items():
            for i, (a, yaw_a) in enumerate(apps):
                for b, yaw_b in apps[i + 1:]:
                    if a[1] == b[1]:
                        continue  # same approach road
                    # same group => opposite approaches
                    assert abs(wrap_angle(yaw_a - yaw_b)) > math.radians(150)
                    for _, dha, pa in movements(m, a):
                        for _, dhb, pb in movements(m, b):
                            if polylines_intersect(pa, pb):
                                # only a permissive left turn may cross the opposite flow
                                assert dha > math.radians(30) or dhb > math.radians(30), (
                                    j.id, group, a, b)


@pytest.mark.parametrize("name", FAST)
def test_lane_graph_strongly_connected(name):
    m = get_town(name)

    def reach(nbrs):
        seen, q = {m.lane_indices[0]}, deque([m.lane_indices[0]])
        while q:
            for v in nbrs(q.popleft()):
                if v not in seen:
                    seen.add(v)
                    q.append(v)
        return seen

    assert len(reach(m.successors)) == len(m.lane_indices)
    assert len(reach(m.predecessors)) == len(m.lane_indices)


@pytest.mark.parametrize("name", FAST)
def test_spawns_parking_sidewalks(name):
    m = get_town(name)
    assert len(m.spawn_points) > 100
    for x, y, yaw in m.spawn_points:
        q = m.lane_at((x, y), heading=yaw)
        assert q.on_lane and abs(q.lateral) < 1e-6 and m.in_junction((x, y)) is None
        assert m.junction_of_lane(q.lane_index) is None
    by_lane = {}
    for x, y, yaw in m.spawn_points:
        q = m.lane_at((x, y), heading=yaw)
        by_lane.setdefault(q.lane_index, []).append(q.s)
    for ss in by_lane.values():
        assert np.all(np.diff(sorted(ss)) >= 10.0 - 1e-6)
    assert len(m.parking_spots) > 20
    for x, y, yaw in m.parking_spots:
        q = m.lane_at((x, y), heading=yaw)
        # beside the outer lane: centre 3 m right of the lane centre (1.75 + 1.25)
        assert q.lateral == pytest.approx(-3.0) and not m.is_drivable((x, y))
    g = m.sidewalk_graph
    adj = {i: set() for i in range(len(g.nodes))}
    for a, b in g.edges:
        adj[a].add(b)
        adj[b].add(a)
    seen, q = {0}, deque([0])
    while q:
        for v in adj[q.popleft()]:
            if v not in seen:
                seen.add(v)
                q.append(v)
    assert len(seen) == len(g.nodes)
    assert set(g.edge_crosswalk[g.edge_crosswalk >= 0].tolist()) == set(range(len(m.crosswalks)))
    for node in g.nodes:
        assert not m.is_drivable(node)


def test_town_build_is_deterministic():
    a, b = RECIPES["town01"](), RECIPES["town01"]()
    assert a.lane_indices == b.lane_indices
    assert np.array_equal(a.spawn_points, b.spawn_points)
    assert np.array_equal(a.parking_spots, b.parking_spots)
    assert len(a.layers.buildings) == len(b.layers.buildings)
    for x, y in zip(a.layers.buildings, b.layers.buildings):
        assert np.array_equal(x.polygon, y.polygon) and x.height == y.height
    assert get_town("town01") is get_town("town01")


def test_town_names_and_unknown():
    assert TOWN_NAMES[0] == "town01"
    with pytest.raises(KeyError, match="known towns"):
        get_town("nowhere")
