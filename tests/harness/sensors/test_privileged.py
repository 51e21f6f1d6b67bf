"""Privileged outputs: BEV, objects, hazard ahead, future trajectories."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from harness.sensors.privileged import (
    POINTPILLARS_BEV,
    BEVConfig,
    HazardKind,
    future_trajectories,
    hazard_ahead,
    object_list,
    privileged_view,
)
from harness.sensors.synthetic import CAR, PED, ego, state, street_map
from harness.world.layout import LightState, StopLine, StopSign


def test_bev_grid_matches_the_street_analytically():
    """The street: road y in [-7, 7] (all x) plus x in [40, 54] (all y)."""
    m = street_map()
    bev = privileged_view(state(ego(0.0, -1.75, 0.0)), m, bev=POINTPILLARS_BEV).bev
    assert bev.shape == (3, 320, 320) and bev.dtype == bool
    road, line, unavail = bev
    assert (road ^ unavail).all()
    expect = (80 * 14 + 14 * 80 - 14 * 14) / (80 * 80)
    assert road.mean() == pytest.approx(expect, abs=0.01)
    # row of x = 20 m: road for ego-frame y in [-8.75, 5.25] (y_ego = -world y - 1.75)
    row = int((70 - 20) / 0.25)
    cols = np.flatnonzero(road[row])
    y_of = lambda j: -40 + (j + 0.5) * 0.25  # noqa: E731
    assert y_of(cols[0]) == pytest.approx(-8.75, abs=0.3)
    assert y_of(cols[-1]) == pytest.approx(5.25, abs=0.3)
    # the yellow centre line (world y = 0) is 1.75 m to the ego's left
    j = int((-1.75 + 40) / 0.25)
    assert line[row, j - 1: j + 1].any()
    # the side street is ahead at x in [40, 54] over the whole width
    assert road[int((70 - 47) / 0.25)].all()


def test_bev_follows_the_ego_heading_and_resolution():
    m = street_map()
    # facing west (-x) at world (100, 1.75): its right is north, road ego y in [-8.75, 5.25]
    bev = privileged_view(state(ego(100.0, 1.75, math.pi)), m,
                          bev=BEVConfig(resolution=0.5)).bev
    assert bev.shape == (3, 160, 160)
    row = int((70 - 20) / 0.5)
    cols = np.flatnonzero(bev[0][row])
    assert -40 + (cols[0] + 0.5) * 0.5 == pytest.approx(-8.75, abs=0.5)
    assert -40 + (cols[-1] + 0.5) * 0.5 == pytest.approx(5.25, abs=0.5)
    with pytest.raises(ValueError):
        BEVConfig(resolution=0.0)


def test_object_list_has_every_actor():
    st = state(ego(), [(4, CAR, 10.0, 2.0, 0.5, 4.5, 1.9, 1.5, 3.0),
                       (9, PED, 5.0, 8.0, 0.0, 0.5, 0.5, 1.8)])
    ob = object_list(st)
    assert ob.ids.tolist() == [4, 9] and ob.cls.tolist() == [CAR, PED]
    assert ob.vx[0] == pytest.approx(3 * math.cos(0.5)) and ob.length[0] == 4.5


@dataclass
class Lane:
    x0: float
    length: float

    def local_coordinates(self, xy):
        return float(xy[0] - self.x0), 0.0


class LaneMap:
    """street_map plus two lanes along y = -1.75: a->b (x 0..100), b->c (x 100..200)."""

    def __init__(self):
        base = street_map()
        self.layers, self.traffic_lights = base.layers, base.traffic_lights
        self.sign = StopSign(3, 1, (150.0, -8.5, 2.0), 0.0,
                             (StopLine(("b", "c", 0), (150.0, -7.0), (150.0, 0.0), 50.0),))
        self.stop_signs = (self.sign,)
        self.lanes = {("a", "b", 0): Lane(0.0, 100.0), ("b", "c", 0): Lane(100.0, 100.0)}

    def lane(self, li):
        return self.lanes[li]

    def lane_at(self, xy, heading=None):
        return None

    def successors(self, li):
        return (("b", "c", 0),) if li == ("a", "b", 0) else ()

    def control_for_lane(self, li):
        return {("a", "b", 0): self.traffic_lights[0], ("b", "c", 0): self.sign}.get(li)


def test_hazard_ahead_follows_the_lanes():
    m = LaneMap()
    on = ("a", "b", 0)
    hz = hazard_ahead(state(ego(60.0, lane_index=on), lights={7: LightState.GREEN}), m)
    assert hz.kind is HazardKind.TRAFFIC_LIGHT and hz.id == 7
    assert hz.state is LightState.GREEN and hz.distance == pytest.approx(34.5)
    # past the stop line the light is behind; the stop sign 54 m ahead is beyond 50 m
    assert hazard_ahead(state(ego(96.0, lane_index=on)), m) is None
    hz = hazard_ahead(state(ego(96.0, lane_index=on)), m, lookahead=60.0)
    assert hz.kind is HazardKind.STOP_SIGN and hz.state is None
    assert hz.distance == pytest.approx(54.0)
    assert hazard_ahead(state(ego(60.0)), m) is None  # no lane known


def test_future_trajectories_from_a_rollout():
    states = []
    for k in range(5):
        rows = [(1, CAR, 10.0 + k, 0.0, 0.0, 4.5, 1.9, 1.5), (2, PED, 0.0, 5.0 + k, 0, .5, .5, 1.8)]
        if k < 3:
            rows.append((3, CAR, -5.0, -k * 2.0, 0.0, 4.5, 1.9, 1.5))
        states.append(state(ego(x=float(k)), rows, t=0.05 * k, frame=k))
    fut = future_trajectories(states, horizon=4, start=0)
    assert fut.ids.tolist() == [1, 3]  # vehicles only
    assert np.allclose(fut.t, [0.05, 0.10, 0.15, 0.20])
    assert np.allclose(fut.ego[:, 0], [1, 2, 3, 4])
    assert np.allclose(fut.xy[0, :, 0], [11, 12, 13, 14])
    assert fut.valid[1].tolist() == [True, True, False, False]
    assert np.allclose(fut.xy[1, :2, 1], [-2.0, -4.0])
    late = future_trajectories(states, horizon=4, start=3)
    assert np.isnan(late.ego[1:]).all() and late.valid[:, 1:].sum() == 0


def test_hazard_on_a_real_town_lane():
    from harness.world.towns import get_town

    m = get_town("town01")
    tl = m.traffic_lights[0]
    sl = tl.stop_lines[0]
    lane = m.lane(sl.lane_index)
    x, y = lane.position(sl.s - 30.0, 0.0)
    e = ego(float(x), float(y), float(lane.heading_at(sl.s - 30.0)))
    for lane_index in (None, sl.lane_index):  # from lane_at, or from the state
        st = state(ego(e.x, e.y, e.yaw, lane_index=lane_index),
                   lights={tl.id: LightState.YELLOW})
        view = privileged_view(st, m)
        hz = view.hazard
        assert view.town == st.town  # privileged agents look the map up by this name
        assert hz.kind is HazardKind.TRAFFIC_LIGHT and hz.id == tl.id
        assert hz.state is LightState.YELLOW
        assert hz.distance == pytest.approx(30.0, abs=0.01)
    bev = privileged_view(st, m, bev=POINTPILLARS_BEV).bev
    assert bev[0][int(70 / 0.25) - 2: int(70 / 0.25) + 2, 158:162].all()  # road under the ego
