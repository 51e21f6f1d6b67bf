"""TownMap queries against hand-computed answers on the mini test grid."""

import math

import numpy as np
import pytest

from harness.world.layout import JunctionControl, StopSign, TrafficLight
from harness.world.towns import mini_town as _mini


@pytest.fixture(scope="module")
def mini_town():
    """The 3 x 3 test grid of harness.world.towns.catalog.mini (hand-known geometry)."""
    return _mini()

D = 8.25  # junction mouth distance
R_RIGHT = D - 1.75  # right-turn radius on the lane centre
R_LEFT = D + 1.75


def test_lane_at_straight_lane_sign_s_heading(mini_town):
    # northbound lane J10 -> J11 runs along x = 101.75 from y = 8.25 to 91.75
    q = mini_town.lane_at((101.75 + 0.5, 50.0))
    assert q.lane_index == ("J10:N:out", "J11:S:in", 0)
    assert q.s == pytest.approx(50.0 - D)
    assert q.lateral == pytest.approx(-0.5)  # right of the direction of travel
    assert q.heading == pytest.approx(math.pi / 2)
    assert q.width == pytest.approx(3.5) and q.on_lane
    q2 = mini_town.lane_at((101.75 - 0.5, 50.0), heading=math.pi / 2)
    assert q2.lateral == pytest.approx(0.5)  # left of travel, towards the centre line
    # the southbound lane is chosen when the point is west of the centre line
    q3 = mini_town.lane_at((98.0, 50.0))
    assert q3.lane_index == ("J11:S:out", "J10:N:in", 0)
    assert q3.heading == pytest.approx(-math.pi / 2)
    assert q3.lateral == pytest.approx(-0.25)


def test_lane_at_right_turn_arc(mini_town):
    # right turn S -> E in J11: centre (108.25, 91.75), radius 6.5, clockwise
    lane_idx = ("J11:S:in", "J11:E:out", 0)
    lane = mini_town.lane(lane_idx)
    assert lane.length == pytest.approx(R_RIGHT * math.pi / 2)
    c = np.array([100.0 + D, 100.0 - D])
    ang = 3 * math.pi / 4  # half way round
    for delta in (0.4, -0.4):
        p = c + (R_RIGHT + delta) * np.array([math.cos(ang), math.sin(ang)])
        q = mini_town.lane_at(p, heading=math.pi / 4)
        assert q.lane_index == lane_idx
        assert q.s == pytest.approx(R_RIGHT * math.pi / 4)
        assert q.heading == pytest.approx(math.pi / 4)
        # outside a clockwise arc is to the driver's left
        assert q.lateral == pytest.approx(delta)


def test_lane_at_left_turn_arc(mini_town):
    # left turn S -> W: centre (91.75, 91.75), radius 10, counter-clockwise
    lane_idx = ("J11:S:in", "J11:W:out", 0)
    c = np.array([100.0 - D, 100.0 - D])
    ang = math.pi / 4
    p = c + (R_LEFT - 0.3) * np.array([math.cos(ang), math.sin(ang)])  # towards the centre
    q = mini_town.lane_at(p, heading=3 * math.pi / 4)
    assert q.lane_index == lane_idx
    assert q.lateral == pytest.approx(0.3)
    assert q.s == pytest.approx(R_LEFT * math.pi / 4)
    assert q.heading == pytest.approx(3 * math.pi / 4)


def test_lane_at_far_away_is_none(mini_town):
    assert mini_town.lane_at((5000.0, 5000.0)) is None
    q = mini_town.lane_at((100 + 6 + 1.5, 50.0))  # on the sidewalk: closest lane, off it
    assert q is not None and not q.on_lane


def test_in_junction(mini_town):
    j11 = mini_town.in_junction((100.0, 100.0))
    assert j11 is not None
    assert mini_town.junctions[j11].center == (100.0, 100.0)
    assert mini_town.in_junction((107.0, 105.0)) == j11  # east arm mouth, inside the box
    assert mini_town.in_junction((107.0, 107.0)) is None  # behind the curb corner (106, 106)
    assert mini_town.in_junction((100.0, 100.0 + D + 1.0)) is None  # on the north road
    assert mini_town.in_junction((50.0, 50.0)) is None


def test_control_for_lane_light_and_stop(mini_town):
    approach = ("J10:N:out", "J11:S:in", 0)
    rec = mini_town.control_for_lane(approach)
    assert isinstance(rec, TrafficLight)
    assert mini_town.junctions[rec.junction_id].center == (100.0, 100.0)
    assert rec.group == 0  # N-S approaches are group 0
    sl = mini_town.stop_line(approach)
    # 3 m crosswalk + 1 m gap before the mouth at y = 91.75
    assert sl.s == pytest.approx(mini_town.lane(approach).length - 4.0)
    ys = (sl.start[1], sl.end[1])
    assert ys == pytest.approx((87.75, 87.75))
    assert sorted((sl.start[0], sl.end[0])) == pytest.approx([100.0, 103.5])
    # the all-way stop J10 at (100, 0): its north approach (southbound lane)
    stop_app = ("J11:S:out", "J10:N:in", 0)
    ss = mini_town.control_for_lane(stop_app)
    assert isinstance(ss, StopSign)
    assert mini_town.junctions[ss.junction_id].control == JunctionControl.STOP
    assert mini_town.stop_line(stop_app).start[1] == pytest.approx(D + 4.0)
    assert mini_town.control_for_lane(("J11:N:out", "J12:S:in", 0)) is not None
    assert mini_town.control_for_lane(("J11:S:in", "J11:E:out", 0)) is None  # connector


def test_lane_graph_and_neighbours(mini_town):
    approach = ("J10:N:out", "J11:S:in", 0)
    succ = set(mini_town.successors(approach))
    assert succ == {("J11:S:in", "J11:N:out", 0), ("J11:S:in", "J11:E:out", 0),
                    ("J11:S:in", "J11:W:out", 0)}
    for s in succ:
        assert approach in mini_town.predecessors(s)
        assert mini_town.junction_of_lane(s) is not None
    assert mini_town.left_neighbour(approach) is None  # single-lane road
    assert mini_town.right_neighbour(approach) is None


def test_is_drivable_and_speed(mini_town):
    assert mini_town.is_drivable((101.75, 50.0))
    assert mini_town.is_drivable((100.0, 100.0))
    assert not mini_town.is_drivable((100.0 + 7.5, 50.0))  # sidewalk
    assert not mini_town.is_drivable((50.0, 50.0))
    assert mini_town.speed_limit(("J10:N:out", "J11:S:in", 0)) == pytest.approx(30 / 3.6)


def test_lanes_near(mini_town):
    near = mini_town.lanes_near((100.0, 50.0), 2.0)
    assert set(near) == {("J10:N:out", "J11:S:in", 0), ("J11:S:out", "J10:N:in", 0)}
    assert mini_town.lanes_near((50.0, 50.0), 2.0) == []


def test_town_map_is_read_only(mini_town):
    with pytest.raises(AttributeError):
        mini_town.name = "x"
    with pytest.raises(ValueError):
        mini_town.spawn_points[0, 0] = 1.0


def test_roundabout_ring_lane_and_island():
    from harness.world.towns import get_town

    m = get_town("town03")  # roundabout J22 at (310, 310), ring centre-line radius 20 m
    th = math.radians(45)  # ring lane from the E entry (30 deg) to the N exit (60 deg)
    p = (310 + 20.5 * math.cos(th), 310 + 20.5 * math.sin(th))
    q = m.lane_at(p, heading=th + math.pi / 2)
    assert q.lane_index == ("J22:ring:E:e", "J22:ring:N:x", 0)
    assert q.lateral == pytest.approx(-0.5)  # outside a counter-clockwise ring = right
    assert q.s == pytest.approx(20.0 * math.radians(15))
    assert q.heading == pytest.approx(th + math.pi / 2)
    jid = m.in_junction(p)
    assert jid is not None and m.junctions[jid].control == JunctionControl.UNCONTROLLED
    assert m.in_junction((310.0, 310.0)) is None and not m.is_drivable((310.0, 310.0))
    assert m.lane(q.lane_index).priority > m.lane(("J22:S:in", "J22:S0>ring:0", 0)).priority
    assert m.control_for_lane(m.predecessors(("J22:S:in", "J22:S0>ring:0", 0))[0]) is None


def test_highway_median_is_not_drivable():
    from harness.world.towns import get_town

    m = get_town("town04")  # bypass leg 1 on y = 150: 3 m median, 2 x 3.75 m lanes each way
    assert not m.is_drivable((1000.0, 150.0))
    q = m.lane_at((1000.0, 150.0 - 1.5 - 3.75 / 2))  # inner eastbound lane centre
    assert q.on_lane and q.heading == pytest.approx(0.0) and q.lateral == pytest.approx(0.0)
    assert q.lane_index[2] == 0 and m.right_neighbour(q.lane_index)[2] == 1
    assert m.left_neighbour(q.lane_index) is None
    assert m.speed_limit(q.lane_index) == pytest.approx(90 / 3.6)
    assert any(abs(a.polygon[:, 1].mean() - 150.0) < 0.5 and a.height > 0
               for a in m.layers.unavailable)


def test_lane_index_is_local_not_a_scan():
    """lane_at examines only the lanes registered in the query's grid cell: on the
    largest town that is a handful out of hundreds, and the answer equals the
    brute-force closest lane."""
    from harness.world.map import _local
    from harness.world.towns import get_town

    m = get_town("town09")
    grid = m._lane_grid
    rng = np.random.default_rng(3)
    pts = m.spawn_points[rng.integers(len(m.spawn_points), size=300), :2]
    pts = pts + rng.normal(0.0, 1.0, pts.shape)
    counts = [len(grid.cell_candidates(x, y)) for x, y in pts]
    assert len(m.lane_indices) > 600 and max(counts) <= 40 and np.mean(counts) < 12
    for x, y in pts[:60]:
        brute = min(range(len(m.lane_indices)), key=lambda k: (
            lambda s, lat, _h, _w, ln: abs(lat) + max(s - ln, 0) + max(-s, 0))(
                *_local(m._params[k], x, y)))
        q = m.lane_at((x, y))
        s, lat, _, _, ln = _local(m._params[brute], x, y)
        assert abs(q.lateral) + max(q.s - m.lane(q.lane_index).length, 0) + max(-q.s, 0) == (
            pytest.approx(abs(lat) + max(s - ln, 0) + max(-s, 0)))
