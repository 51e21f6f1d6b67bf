"""RouteCriteria on a real town (town01): a red light and a stop sign on planned routes.

The ego is scripted along the planned dense route (0.5 m per tick, 10 m/s, route yaw),
so it stays on its lanes: the only infractions are the ones the test provokes.
"""

import numpy as np
import pytest

from harness.criteria import EventKind, RouteCriteria, RouteStatus
from harness.world.layout import LightState

towns = pytest.importorskip("harness.world.towns")


@pytest.fixture(scope="module")
def town01():
    return towns.get_town("town01")


def _route_through(town, line):
    """A planned route from 40 m before ``line`` through its junction and 30 m beyond."""
    p0 = town.lane(line.lane_index).position(line.s - 40.0, 0.0)
    through = town.successors(line.lane_index)[0]
    p1 = town.lane(town.successors(through)[0]).position(30.0, 0.0)
    return town.plan_route(np.array([p0, p1]))


def _drive(kit, crit, route, lights, stop_at_s=None):
    pts = np.asarray(route.points)
    accum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))))
    samples = []
    for s in np.arange(0.0, accum[-1] + 1.0, 0.5):
        samples.append((s, 10.0))
        if stop_at_s is not None and abs(s - stop_at_s) < 0.25:
            samples += [(s, 0.0)] * 20
    status = None
    for k, (s, v) in enumerate(samples):
        s = min(s, accum[-1] + 0.5)
        i = min(int(np.searchsorted(accum, s, side="right")) - 1, len(pts) - 1)
        yaw = float(route.yaw[i])
        x = np.interp(s, accum, pts[:, 0]) + max(s - accum[-1], 0.0) * np.cos(yaw)
        y = np.interp(s, accum, pts[:, 1]) + max(s - accum[-1], 0.0) * np.sin(yaw)
        _, status = crit.update(kit.make_state(k / 20, x, y, yaw=yaw, speed=v, lights=lights))
        if status is not None:
            break
    return status


@pytest.mark.parametrize("profile", ["lb1", "lb2"])
def test_red_light_on_a_real_junction(kit, town01, profile):
    light = town01.traffic_lights[0]
    route = _route_through(town01, light.stop_lines[0])
    all_red = {tl.id: LightState.RED for tl in town01.traffic_lights}
    crit = RouteCriteria(profile, route, town01)
    status = _drive(kit, crit, route, all_red)
    assert status is RouteStatus.COMPLETED
    assert [(e.kind, e.other_id) for e in crit.events] == [(EventKind.RED_LIGHT, light.id)]

    all_green = {tl.id: LightState.GREEN for tl in town01.traffic_lights}
    clean = RouteCriteria(profile, route, town01)
    expected = RouteStatus.PERFECT if profile == "lb2" else RouteStatus.COMPLETED
    assert _drive(kit, clean, route, all_green) is expected
    assert clean.events == () and clean.outside_lanes_percentage == 0.0


def test_stop_sign_on_a_real_junction(kit, town01):
    sign = town01.stop_signs[0]
    line = sign.stop_lines[0]
    route = _route_through(town01, line)
    ran = RouteCriteria("lb1", route, town01)
    assert _drive(kit, ran, route, {}) is RouteStatus.COMPLETED
    assert [(e.kind, e.other_id) for e in ran.events] == [(EventKind.STOP, sign.id)]

    stopped = RouteCriteria("lb1", route, town01)  # full stop 2 m before the line
    assert _drive(kit, stopped, route, {}, stop_at_s=38.0) is RouteStatus.COMPLETED
    assert stopped.events == ()
