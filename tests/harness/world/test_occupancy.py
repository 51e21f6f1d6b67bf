"""Lane occupancy: sorted per-lane queries and follower search back along the graph."""

import pytest

from harness.world.occupancy import LaneOccupancy, Occupant, follower_along

A, B, C = ("a", "b", 0), ("b", "c", 0), ("x", "b", 0)  # A and C both lead into B


class _Info:
    def __init__(self, length, predecessors):
        self.length, self.predecessors = length, predecessors


class _Graph:
    _infos = {A: _Info(100.0, ()), B: _Info(50.0, (A, C)), C: _Info(30.0, ())}

    def info(self, li):
        return self._infos[li]


def _occ(entries):
    o = LaneOccupancy()
    o.rebuild([(li, Occupant(s, vid, 2.4, 5.0)) for li, s, vid in entries])
    return o


def test_first_ahead_and_last_behind_skip_the_asker():
    occ = _occ([(A, 10.0, 1), (A, 30.0, 2), (A, 30.0, 3), (B, 5.0, 4)])
    assert occ.first_ahead(A, 10.0, 1).id == 2
    assert occ.first_ahead(A, 30.0, 2).id == 3
    assert occ.first_ahead(A, 31.0, 9) is None
    assert occ.last_behind(A, 30.0, 9).id == 1
    assert occ.last_behind(A, 10.0, 9) is None
    assert occ.first_ahead(("n", "o", 0), 0.0, 9) is None


def test_follower_found_across_lanes_at_graph_distance():
    occ = _occ([(A, 90.0, 1), (C, 5.0, 2)])
    d, o = follower_along(occ, _Graph(), B, 4.0, exclude=9)
    assert o.id == 1 and d == pytest.approx(4.0 + 100.0 - 90.0)  # nearer than C's (29 m)
    occ = _occ([(A, 20.0, 1)])
    assert follower_along(occ, _Graph(), B, 4.0, exclude=9)[0] == pytest.approx(84.0)
    assert follower_along(_occ([]), _Graph(), B, 4.0, exclude=9) is None
