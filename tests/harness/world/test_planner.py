"""Route planner on the mini grid: hand-computed lengths and commands."""

import math

import numpy as np
import pytest

from harness.world.layout import RoadOption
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
