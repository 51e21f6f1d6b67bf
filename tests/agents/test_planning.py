"""Unit tests of agents/planning.py on synthetic scenes."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from agents.planning import EXPERT, RULE_BASED, Planner, Reason
from agents.scene import EgoPose, Hazard, HazardKind, Scene
from harness.world.layout import DenseRoute, LightState, RoadOption


def _route(n=200, junction=None):
    pts = np.stack([np.arange(n, dtype=float), np.zeros(n)], -1)
    cmds = np.full(n, int(RoadOption.LANEFOLLOW))
    if junction is not None:
        cmds[junction[0]:junction[1]] = int(RoadOption.STRAIGHT)
    return DenseRoute(pts, np.zeros(n), cmds, tuple(("a", "b", 0) for _ in range(n)),
                      float(n - 1))


def _objs(rows):
    """rows: (id, cls, x, y, yaw, speed)."""
    a = np.array(rows, float).reshape(-1, 6)
    return SimpleNamespace(ids=a[:, 0].astype(int), cls=a[:, 1].astype(int), x=a[:, 2],
                           y=a[:, 3], yaw=a[:, 4], speed=a[:, 5],
                           vx=a[:, 5] * np.cos(a[:, 4]), vy=a[:, 5] * np.sin(a[:, 4]),
                           length=np.full(len(a), 4.8), width=np.full(len(a), 2.0))


def _plan(config, rows=(), hazard=None, speed=8.0, x=10.0, route=None, t=0.0, planner=None):
    p = planner or Planner(config)
    if planner is None:
        p.reset(route or _route())
    scene = Scene(t, EgoPose(x, 0.0, 0.0, speed), _objs(list(rows)), hazard, 8.0)
    return p, p.plan(scene)


def test_free_road_cruises_at_the_limit():
    _, plan = _plan(EXPERT)
    assert plan.reason is Reason.CRUISE and plan.target_speed == pytest.approx(8.0)
    np.testing.assert_allclose(plan.aim, [10.0 + 2.0 + 0.35 * 8.0, 0.0], atol=1e-9)


def test_red_light_stop_constraint_is_sqrt_2ad_and_latched():
    hz = Hazard(HazardKind.TRAFFIC_LIGHT, 4, LightState.RED, 8.0)
    p, plan = _plan(EXPERT, hazard=hz)
    d = 8.0 - EXPERT.line_margin
    assert plan.reason is Reason.LIGHT
    assert plan.target_speed == pytest.approx(math.sqrt(2 * EXPERT.comfort_decel * d))
    # a yellow too close to stop comfortably is run through, and stays so
    hz_y = Hazard(HazardKind.TRAFFIC_LIGHT, 5, LightState.YELLOW, 5.0)
    p, plan = _plan(EXPERT, hazard=hz_y, speed=9.0)
    assert plan.reason is Reason.CRUISE
    hz_r = Hazard(HazardKind.TRAFFIC_LIGHT, 5, LightState.RED, 4.0)
    _, plan = _plan(EXPERT, hazard=hz_r, speed=9.0, planner=p, t=0.05)
    assert plan.reason is Reason.CRUISE


def test_leader_in_corridor_gives_following_constraint():
    c = EXPERT
    # leader 20 m ahead (centres) at 5 m/s on the route; ego at 8 m/s
    p, plan = _plan(RULE_BASED, rows=[(1, 0, 30.0, 0.3, 0.0, 5.0)])
    assert plan.reason is Reason.OBSTACLE and plan.actor_id == 1
    free = 30.0 - 2.4 - (10.0 + 2.45)  # bumper gap, m (corridor step 1 m)
    gap = c.follow_gap + c.follow_headway * min(8.0, 5.0 + 2.0)
    d = math.floor(free) - gap
    assert plan.target_speed == pytest.approx(math.sqrt(25 + 2 * c.comfort_decel * d), abs=0.3)
    # the same car in the next lane is not in the corridor
    _, plan = _plan(RULE_BASED, rows=[(1, 0, 30.0, 3.5, 0.0, 5.0)])
    assert plan.reason is Reason.CRUISE


def test_forecast_only_in_expert_and_longer_in_junctions():
    # A car driving up to the route at 7 m/s, reaching it at t = 1.6 s at the point
    # the ego (8 m/s from x = 10) reaches then: a collision course.
    rows = [(2, 0, 22.8, -11.2, math.pi / 2, 7.0)]
    _, plan = _plan(EXPERT, rows=rows)
    assert plan.reason is Reason.FORECAST and plan.actor_id == 2
    _, plan = _plan(RULE_BASED, rows=rows)
    assert plan.reason is Reason.CRUISE
    # the same at t = 3.2 s: only the 4 s junction horizon sees it (not binding yet:
    # the ego can still stop before the conflict point 25.6 m ahead)
    far = [(2, 0, 35.6, -22.4, math.pi / 2, 7.0)]
    p, plan = _plan(EXPERT, rows=far)
    assert plan.reason is Reason.CRUISE and p.conflict is None
    p, plan = _plan(EXPERT, rows=far, route=_route(junction=(20, 45)))
    assert plan.reason is Reason.CRUISE
    who, t_c, s_c = p.conflict
    assert who == 2 and 2.8 <= t_c <= 3.4 and 22.0 < s_c < 28.0


def test_stop_sign_served_after_standstill():
    hz = Hazard(HazardKind.STOP_SIGN, 9, None, 1.5)
    p, plan = _plan(EXPERT, hazard=hz, speed=0.0)
    assert plan.reason is Reason.STOP_SIGN
    assert plan.target_speed == pytest.approx(math.sqrt(2 * 3.0 * (1.5 - EXPERT.line_margin)))
    for k in range(1, 30):
        _, plan = _plan(EXPERT, hazard=hz, speed=0.0, planner=p, t=0.05 * k)
    assert 9 in p.served_stops and plan.reason is Reason.CRUISE


def test_crossing_pedestrian_stops_the_front_before_its_path():
    # A pedestrian at x = 24 walking up to the route at 1.5 m/s from 4 m to its right;
    # the ego (x = 10, 6 m/s) would meet it within 2 s. The stop must keep the
    # ego's front a pedestrian gap short of x = 24 - 0.25 (the walker's path).
    rows = [(3, 1, 24.0, -4.0, math.pi / 2, 1.5)]
    a = np.array(rows, float)
    objs = _objs(rows)
    objs.length, objs.width = np.full(1, 0.5), np.full(1, 0.5)
    p = Planner(EXPERT)
    p.reset(_route())
    plan = p.plan(Scene(0.0, EgoPose(10.0, 0.0, 0.0, 6.0), objs, None, 8.0))
    assert plan.reason is Reason.FORECAST and plan.actor_id == 3 and a.shape == (1, 6)
    front_stop = 10.0 + plan.stop_distance + 2.45
    assert front_stop <= 24.0 - 0.25 - EXPERT.pedestrian_gap + 1.0
