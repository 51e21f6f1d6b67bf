"""The route planner: the sparse GNSS target and command (LAV RoutePlanner rules)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.interactionnet.config import Behavior
from agents.interactionnet.navigation import (
    NavigatorConfig,
    RouteNavigator,
    behavior,
    compass_to_yaw,
    to_ego,
)


def test_navigator_pops_reached_points_and_returns_the_next():
    pts = np.array([[0.0, 0], [50, 0], [100, 0], [100, 50]])
    nav = RouteNavigator(pts, np.array([4, 4, 1, 4]))
    assert nav.step(np.array([0.0, 0]))[0].tolist() == [50, 0]
    target, cmd = nav.step(np.array([40.0, 0]))  # 10 m from point 1: reached
    assert target.tolist() == [100, 0] and cmd == 1
    assert nav.step(np.array([10.0, 0]))[0].tolist() == [100, 0]  # never goes back
    assert nav.step(np.array([100.0, 45]))[0].tolist() == [100, 50]  # stays on the last


def test_single_point_route_returns_it():
    nav = RouteNavigator(np.array([[3.0, 4.0]]), np.array([2]))
    target, cmd = nav.step(np.zeros(2))
    assert target.tolist() == [3.0, 4.0] and cmd == 2


def test_frames_and_commands():
    # Ego at the origin facing world +y: a target 10 m north is ahead, one 10 m east right.
    np.testing.assert_allclose(to_ego(np.array([0.0, 10.0]), np.zeros(2), math.pi / 2),
                               [10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(to_ego(np.array([10.0, 0.0]), np.zeros(2), math.pi / 2),
                               [0.0, 10.0], atol=1e-12)
    assert math.isclose(compass_to_yaw(math.pi / 2), 0.0, abs_tol=1e-12)  # east = +x
    assert behavior(1) is Behavior.LEFT and behavior(4) is Behavior.FOLLOW
    assert behavior(-1) is Behavior.FOLLOW


def test_hold_turns_keeps_a_junction_command_until_its_segment_is_left():
    from agents.interactionnet.navigation import NavigatorConfig

    # Follow to (100, 0), a left junction from there to (100, 20), follow after it.
    pts = np.array([[0.0, 0], [50, 0], [100, 0], [100, 20], [100, 70]])
    cmds = np.array([4, 4, 1, 4, 4])
    where = [np.array(p, float) for p in ([10, 0], [60, 0], [90, 0], [100, 10], [100, 30])]
    plain = RouteNavigator(pts, cmds)
    held = RouteNavigator(pts, cmds, NavigatorConfig(hold_turns=True))
    got_plain = [plain.step(p) for p in where]
    got_held = [held.step(p) for p in where]
    # The target is the same under both rules; only the command differs.
    for (a, _), (b, _) in zip(got_plain, got_held):
        assert a.tolist() == b.tolist()
    # Plain: LEFT only while the junction's first point is the target (50-80 m here).
    assert [c for _, c in got_plain] == [4, 1, 4, 4, 4]
    # Held: also over the last 20 m before the junction and inside it, not after it.
    assert [c for _, c in got_held] == [4, 1, 1, 1, 4]


def test_hold_exit_keeps_the_command_a_set_distance_past_the_junction():
    from agents.interactionnet.navigation import NavigatorConfig

    pts = np.array([[0.0, 0], [50, 0], [100, 0], [100, 20], [100, 70]])  # as above
    cmds = np.array([4, 4, 1, 4, 4])
    where = [np.array(p, float) for p in ([90, 0], [100, 10], [100, 25], [100, 34], [100, 36])]
    nav = RouteNavigator(pts, cmds, NavigatorConfig(hold_turns=True, hold_exit_m=15.0))
    # 5 and 14 m past the junction's last point (100, 20): still LEFT; 16 m: FOLLOW.
    assert [nav.step(p)[1] for p in where] == [1, 1, 1, 1, 4]
    plain = RouteNavigator(pts, cmds, NavigatorConfig(hold_turns=True))  # hold_exit_m 0
    assert [plain.step(p)[1] for p in where] == [1, 1, 4, 4, 4]


def test_navigator_config_checks_its_own_fields():
    assert NavigatorConfig(reach_m=10, hold_exit_m=0).reach_m == 10  # ints are numbers
    for fields, words in [({"reach_m": 0.0}, "reach_m must be a number > 0"),
                          ({"window_m": float("inf")}, "window_m must be a number > 0"),
                          ({"hold_exit_m": -0.5}, "hold_exit_m must be a number >= 0"),
                          ({"hold_turns": "yes"}, "hold_turns must be true or false")]:
        with pytest.raises(ValueError, match=words):
            NavigatorConfig(**fields)
