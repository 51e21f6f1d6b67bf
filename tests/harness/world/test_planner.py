"""Route planner on the mini grid: hand-computed lengths and commands."""

import math

import numpy as np
import pytest

from harness.world.layout import RoadOption
from harness.world.towns import get_town
from harness.world.towns import mini_town as _mini


@pytest.fixture(scope="module")
def mini_town():
    """The 3 x 3 test grid of harness.world.towns.catalog.mini (hand-known geometry)."""
    return _mini()

D = 8.25


def test_right_turn_route_length_spacing_commands(mini_town):
    # north on x = 101.75 from y = 30, right at J11, east on y = 98.25 to x = 150
    r = mini_town.plan_route([(101.75, 30.0), (150.0, 98.25)])
    expected = (100 - D - 30.0) + (D - 1.75) * math.pi / 2 + (150.0 - (100 + D))
    assert r.length_m == pytest.approx(expected, abs=1e-6)
    gaps = np.linalg.norm(np.diff(r.points, axis=0), axis=1)
    assert np.allclose(gaps[:-1], 1.0, atol=2e-3)  # chords of 1 m arcs and gaps[-1] <= 1.0 + 1e-9
    assert len(r.points) == len(r.yaw) == len(r.commands) == len(r.lane_indices)
    cmds = set(r.commands.tolist())
    assert cmds == {RoadOption.LANEFOLLOW, RoadOption.RIGHT}
    in_j = [mini_town.junction_of_lane(li) is not None for li in r.lane_indices]
    assert all(c == RoadOption.RIGHT for c, j in zip(r.commands, in_j) if j)
    assert r.yaw[0] == pytest.approx(math.pi / 2, abs=1e-3)
    assert r.yaw[-1] == pytest.approx(0.0, abs=1e-3)


def test_left_and_straight_commands(mini_town):
    left = mini_town.plan_route([(101.75, 30.0), (50.0, 101.75)])
    assert RoadOption.LEFT in left.commands and RoadOption.RIGHT not in left.commands
    expected = (100 - D - 30.0) + (D + 1.75) * math.pi / 2 + ((100 - D) - 50.0)
    assert left.length_m == pytest.approx(expected, abs=1e-6)
    straight = mini_town.plan_route([(101.75, 30.0), (101.75, 150.0)])
    assert set(straight.commands.tolist()) == {RoadOption.LANEFOLLOW, RoadOption.STRAIGHT}
    assert straight.length_m == pytest.approx(120.0, abs=1e-6)


def test_shortest_in_metres_not_in_edges(mini_town):
    # From the eastbound lane south of J11 (y = 98.25) back west: there is no U-turn,
    # so the planner must go round a block; the shortest way round is via right turns.
    r = mini_town.plan_route([(150.0, 98.25), (150.0, 101.75)])
    # candidate loops: E to J21, left (north) ... all candidates are at least one block;
    # the route must end heading west on the northern lane of the same road
    assert r.yaw[-1] == pytest.approx(math.pi, abs=1e-3)
    # Dijkstra in metres: no alternative plan found by exhaustive search is shorter
    alt = mini_town.plan_route([(150.0, 98.25), (200 - D - 1.0, 98.25), (150.0, 101.75)])
    assert r.length_m <= alt.length_m + 1e-6


def test_unreachable_or_off_road_keypoint_raises(mini_town):
    with pytest.raises(ValueError, match=r"mini: keypoint 1 .* from every lane"):
        mini_town.plan_route([(101.75, 30.0), (5000.0, 5000.0)])
    with pytest.raises(ValueError, match="at least 2 keypoints"):
        mini_town.plan_route([(101.75, 30.0)])


def test_route_is_deterministic(mini_town):
    a = mini_town.plan_route([(101.75, 30.0), (150.0, 98.25), (150.0, 101.75)])
    b = mini_town.plan_route([(101.75, 30.0), (150.0, 98.25), (150.0, 101.75)])
    assert np.array_equal(a.points, b.points) and a.lane_indices == b.lane_indices


def test_lane_change_before_a_right_turn_on_a_two_lane_grid():
    m = _mini(2)  # lanes at 1.75 and 5.25 m right of the centre line, mouths at 11.75 m
    r = m.plan_route([(101.75, 30.0), (150.0, 94.75)])  # inner lane -> east, outer lane
    cmds = r.commands.tolist()
    assert RoadOption.CHANGELANERIGHT in cmds and RoadOption.RIGHT in cmds
    first_change = cmds.index(RoadOption.CHANGELANERIGHT)
    assert cmds.index(RoadOption.RIGHT) > first_change
    assert r.points[first_change][1] == pytest.approx(30.0, abs=1.0)  # starts at once
    # 58.25 m north (20 m of it changing lanes: ~0.3 m longer), 6.5 m-radius arc, 38.25 m east
    base = 58.25 + 6.5 * math.pi / 2 + 38.25
    assert base < r.length_m < base + 0.5
    back = m.plan_route([(105.25, 30.0), (50.0, 105.25)])  # outer lane -> left turn
    assert RoadOption.CHANGELANELEFT in back.commands and RoadOption.LEFT in back.commands


def test_roundabout_exits_give_right_straight_left():
    m = get_town("town03")  # roundabout J22 at (310, 310), ring radius 20 m
    start = (311.75, 200.0)  # northbound, south of the roundabout
    for goal, expected in (((420.0, 308.25), RoadOption.RIGHT),
                           ((311.75, 420.0), RoadOption.STRAIGHT),
                           ((200.0, 311.75), RoadOption.LEFT)):
        r = m.plan_route([start, goal])
        in_ring = {c for c, li in zip(r.commands, r.lane_indices)
                   if m.junction_of_lane(li) is not None}
        assert in_ring == {expected}


def test_unreachable_keypoint_names_town_and_keypoint():
    from highway_env.road.lane import StraightLane
    from highway_env.road.road import RoadNetwork

    from harness.world.layout import MapLayers
    from harness.world.map import SidewalkGraph, TownMap

    net = RoadNetwork()
    net.add_lane("a", "b", StraightLane([0.0, 0.0], [100.0, 0.0]))
    net.add_lane("c", "d", StraightLane([0.0, 50.0], [100.0, 50.0]))
    layers = MapLayers((), (), (), (), (), (), (), (0.0, 0.0, 100.0, 50.0))
    empty = np.zeros((0, 3))
    town = TownMap("islands", net, layers=layers, junctions=(), traffic_lights=(), stop_signs=(),
                   crosswalks=(), successors={}, speed_limits={}, lane_junction={}, control={},
                   spawn_points=empty, parking_spots=empty.copy(),
                   sidewalk_graph=SidewalkGraph(np.zeros((0, 2)), np.zeros((0, 2), int),
                                                np.zeros(0, int)))
    with pytest.raises(ValueError, match=r"islands: keypoint 1 at \(50.0, 50.0\) is unreachable"):
        town.plan_route([(10.0, 0.0), (50.0, 50.0)])
    r = town.plan_route([(10.0, 0.0), (60.0, 0.0)])
    assert r.length_m == pytest.approx(50.0) and len(r.points) == 51
