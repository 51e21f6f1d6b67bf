"""Lane-graph walks: the planner rebuilds exactly the walked lanes from the keypoints."""

from __future__ import annotations

import numpy as np
import pytest

from harness.world.towns import get_town
from routes.walk import KEYPOINT_SPACING_M, Walk, crossings, keypoints, random_walk, realise


@pytest.fixture(scope="module")
def town():
    return get_town("town01")


@pytest.mark.parametrize("target", [150.0, 600.0, 1500.0])
def test_walks_realise_to_their_own_lanes(town, target):
    rng = np.random.default_rng(int(target))
    made = 0
    for _ in range(50):
        walk = random_walk(town, rng, lambda length, n, since: length >= target)
        if walk is None:
            continue
        route = realise(town, walk)
        assert route is not None, "keypoints must plan back to the walk"
        assert route.length_m == pytest.approx(walk.length(town), abs=3.0)
        assert target <= route.length_m <= target + 10.0
        assert len(set(walk.lanes)) == len(walk.lanes), "no lane twice"
        for p in route.keypoints:
            assert town.in_junction(p) is None, "keypoints stay out of junction boxes"
        on_lane: dict = {}
        for p in route.keypoints:
            on_lane.setdefault(town.lane_at(p).lane_index, []).append(p)
        for pts in on_lane.values():
            gaps = np.hypot(*np.diff(np.asarray(pts), axis=0).T) if len(pts) > 1 else [0.0]
            assert max(gaps) <= KEYPOINT_SPACING_M + 1.0, "<= 60 m apart along a lane"
        for lane in walk.lanes[1:-1]:
            if town.junction_of_lane(lane) is None and town.lane(lane).length > 4 * 8.0:
                assert lane in on_lane, "every road lane of the walk holds a keypoint"
        made += 1
        if made == 3:
            break
    assert made == 3


def test_junction_stop_rule_counts_junctions(town):
    rng = np.random.default_rng(5)
    for _ in range(50):
        walk = random_walk(town, rng, lambda length, n, since: n >= 3 and since >= 30.0)
        if walk is None:
            continue
        route = realise(town, walk)
        assert route is not None
        entered = sum(1 for a, b in zip(walk.lanes, walk.lanes[1:])
                      if town.junction_of_lane(a) is None and town.junction_of_lane(b)
                      is not None)
        assert entered == 3
        assert route.length_m - route.crossings[-1].s_out >= 30.0 - 1.5
        return
    pytest.fail("no walk found")


def test_crossings_of_a_hand_built_walk(town):
    # from a spawn lane, through the first successor connector, onto the next road
    x, y, yaw = town.spawn_points[0]
    q = town.lane_at((x, y), yaw)
    connector = town.successors(q.lane_index)[0]
    after = town.successors(connector)[0]
    walk = Walk((q.lane_index, connector, after), q.s, 20.0)
    route = realise(town, walk)
    assert route is not None
    (c,) = crossings(town, route.dense)
    assert c.junction_id == town.junction_of_lane(connector)
    lane_rest = town.lane(q.lane_index).length - q.s
    assert c.s_in == pytest.approx(lane_rest, abs=1.5)
    assert c.s_out == pytest.approx(lane_rest + town.lane(connector).length, abs=1.5)
    assert keypoints(town, walk)[0] == (round(float(x), 2), round(float(y), 2))
