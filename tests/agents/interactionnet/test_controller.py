"""Collision-aware controller: crossing vs parallel traffic, steering sign, preview point."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from agents.forecast import boxes_overlap
from agents.interactionnet import InteractionNet
from agents.interactionnet.controller import (
    CollisionAwareController,
    ControllerConfig,
    PlanForControl,
    StopReason,
    _boxes,
    _headings,
    menger_curvature,
)
from agents.interactionnet.synthetic import synthetic_batch
from harness.world.control import validate_control

from .conftest import TINY

T, HZ, SPEED = 20, 4.0, 8.0  # 20 waypoints at 4 Hz, 8 m/s: 2 m per step
STEPS = np.arange(1, T + 1) / HZ


def _straight(speed=SPEED, y=0.0):
    return np.stack([speed * STEPS, np.full(T, y)], -1)


def _plan(others_future=(), poses=(), stop=0.0, plan=None):
    n = len(poses)
    return PlanForControl(
        plan=_straight() if plan is None else plan,
        others_future=np.asarray(others_future, float).reshape(n, T, 2),
        others_pose=np.asarray(poses, float).reshape(n, 3),
        others_size=np.tile([4.5, 2.0], (n, 1)),
        stop_probability=stop,
    )


def test_boxes_packs_and_broadcasts_for_the_shared_box_test():
    # (1, T, 2) centres, (1, T) headings and (N, 1, 2) sizes -> (N, T, 5) boxes.
    centre = np.stack([np.arange(3.0), np.zeros(3)], -1)[None]  # (1, 3, 2)
    yaw = np.full((1, 3), math.pi / 2)
    size = np.array([[[4.0, 2.0]], [[6.0, 3.0]]])  # (2, 1, 2)
    b = _boxes(centre, yaw, size)
    assert b.shape == (2, 3, 5)
    np.testing.assert_array_equal(b[1, 2], [2.0, 0.0, math.pi / 2, 6.0, 3.0])
    # Rotated 90 deg, the 4 x 2 box spans 1 m either side along x: 3.1 m from an
    # axis-aligned 4 x 2 box is clear, 2.9 m is not.
    other = _boxes(np.array([[2.9, 0.0], [3.1, 0.0]]), np.zeros(2), np.array([4.0, 2.0]))
    hit = boxes_overlap(_boxes(np.zeros(2), np.array(math.pi / 2), np.array([4.0, 2.0])), other)
    assert hit.tolist() == [True, False]

def test_crossing_prediction_forces_a_stop():
    # A vehicle 20 m ahead, 20 m to the left, driving right across the ego's path at 8 m/s:
    # both reach (20, 0) at step 10 (2.5 s).
    crossing = np.stack([np.full(T, 20.0), -20.0 + SPEED * STEPS], -1)
    ctrl = CollisionAwareController()
    control, debug = ctrl.step(_plan([crossing], [(20.0, -20.0, math.pi / 2)]), 7.0, 3)
    assert debug.stop_reason is StopReason.COLLISION
    assert debug.collision_with == 0 and 7 <= debug.collision_step <= 11
    assert control.brake == 1.0 and control.throttle == 0.0
    validate_control(control)


def test_collisions_beyond_the_checked_horizon_are_ignored():
    # The crossing of the test above meets the ego at step 10 (index 9 or so): a 6-step
    # horizon (1.5 s) does not see it, a 12-step one does.
    crossing = np.stack([np.full(T, 20.0), -20.0 + SPEED * STEPS], -1)
    plan = _plan([crossing], [(20.0, -20.0, math.pi / 2)])
    short = CollisionAwareController(dataclasses.replace(ControllerConfig(), collision_steps=6))
    _, debug = short.step(plan, 7.0, 3)
    assert debug.stop_reason is StopReason.NONE and debug.collision_with == -1
    longer = CollisionAwareController(dataclasses.replace(ControllerConfig(), collision_steps=12))
    assert longer.step(plan, 7.0, 3)[1].stop_reason is StopReason.COLLISION


def test_parallel_prediction_does_not_stop():
    # Same speed in the next lane, 3.5 m to the right, 5 m ahead: never overlapping.
    parallel = np.stack([5.0 + SPEED * STEPS, np.full(T, 3.5)], -1)
    oncoming = np.stack([60.0 - SPEED * STEPS, np.full(T, -3.5)], -1)
    plan = _plan([parallel, oncoming], [(5.0, 3.5, 0.0), (60.0, -3.5, math.pi)])
    control, debug = CollisionAwareController().step(plan, 3.0, 3)  # below the 4.8 m/s wanted
    assert debug.stop_reason is StopReason.NONE and debug.collision_with == -1
    assert control.brake == 0.0 and control.throttle > 0.0


def test_vehicles_behind_are_ignored_and_static_ones_block():
    behind = np.stack([-10.0 + 10.0 * STEPS, np.zeros(T)], -1)  # fast from behind
    _, debug = CollisionAwareController().step(_plan([behind], [(-10.0, 0.0, 0.0)]), 7.0, 3)
    assert debug.stop_reason is StopReason.NONE
    parked = np.tile([[15.0, 0.0]], (T, 1))  # standing in the ego's lane
    _, debug = CollisionAwareController().step(_plan([parked], [(15.0, 0.0, 0.0)]), 7.0, 3)
    assert debug.stop_reason is StopReason.COLLISION


def test_confident_traffic_stop_forces_a_stop():
    control, debug = CollisionAwareController().step(_plan(stop=0.9), 7.0, 3)
    assert debug.stop_reason is StopReason.TRAFFIC and control.brake == 1.0
    control, debug = CollisionAwareController().step(_plan(stop=0.2), 7.0, 3)
    assert debug.stop_reason is StopReason.NONE


def test_a_stationary_plan_brakes():
    plan = np.tile([[0.05, 0.0]], (T, 1))
    control, debug = CollisionAwareController().step(_plan(plan=plan), 0.0, 3)
    assert debug.stop_reason is StopReason.PLAN and control.brake == 1.0


@pytest.mark.parametrize("side, sign", [(3.0, 1.0), (-3.0, -1.0)])
def test_steering_sign_is_carla(side, sign):
    """A target to the right (y > 0) steers right (steer > 0)."""
    plan = np.stack([SPEED * STEPS, side * STEPS / STEPS[-1]], -1)  # drifting sideways
    control, debug = CollisionAwareController().step(_plan(plan=plan), 7.0, 3)
    assert np.sign(control.steer) == sign and np.sign(debug.angle) == sign


def test_desired_speed_and_throttle_follow_lav():
    cfg = ControllerConfig()
    ctrl = CollisionAwareController(cfg)
    _, debug = ctrl.step(_plan(), 0.0, 3)  # follow-lane: speed ratio 0.6
    assert debug.desired_speed == pytest.approx(SPEED * 0.6)
    control, _ = CollisionAwareController(cfg).step(_plan(), 0.0, 2)  # straight: 0.8
    # First tick: P on clip(6.4 - 0, 0, 0.25) plus I on its mean over 40, capped at 0.8.
    expected = min(cfg.speed.kp * 0.25 + cfg.speed.ki * 0.25 / 40 + cfg.speed.kd * 0.25, 0.8)
    assert control.throttle == pytest.approx(expected)
    control, _ = CollisionAwareController(cfg).step(_plan(), 11.0, 2)  # above 35 km/h
    assert control.throttle == 0.0


def test_preview_point_is_the_waypoint_of_maximum_curvature():
    menger = menger_curvature(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 0.0]]))
    assert menger[1] == pytest.approx(1.0)  # circle through (0,0), (1,1), (2,0): radius 1
    # Straight for 10 m, then a right turn of radius 10 m: max curvature inside the window.
    straight = [(2.0 * (i + 1), 0.0) for i in range(5)]
    arc = [(10.0 + 10 * math.sin(a), 10 * (1 - math.cos(a))) for a in np.linspace(0.2, 1.5, T - 5)]
    plan = np.array(straight + arc)
    ctrl = CollisionAwareController()
    index, kappa = ctrl.preview_point(plan, 3)
    assert 4 <= index <= 9 and kappa > 0.05
    _, debug = ctrl.step(_plan(plan=plan), 7.0, 3)
    assert debug.aim_index == index and debug.angle > 0  # the turn is to the right
    # A straight plan falls back to LAV's per-command aim waypoint.
    assert ctrl.preview_point(_straight(), 3) == (3, 0.0)
    assert ctrl.preview_point(_straight(), 4) == (6, 0.0)


def test_preview_m_aims_past_a_sharp_corner_that_max_curvature_aims_at():
    # 3 m straight at 0.5 m a step, then a right angle: 8.5 m to the right (the probe's
    # plans at a junction, docs/interactionnet.md).
    plan = np.array([(0.5 * (i + 1), 0.0) for i in range(6)]
                    + [(3.0, 0.5 * (i + 1)) for i in range(T - 6 - 3)] + [(3.0, 7.5)] * 3)
    paper = CollisionAwareController()
    i, _ = paper.preview_point(plan, 1)
    assert tuple(plan[i]) == (3.0, 0.0)  # the corner: dead ahead, so no steering
    _, debug = paper.step(_plan(plan=plan), 3.0, 1)
    assert debug.angle == pytest.approx(0.0)
    pursuit = CollisionAwareController(ControllerConfig(preview_m=5.0))
    i, _ = pursuit.preview_point(plan, 1)
    assert tuple(plan[i]) == (3.0, 2.0)  # 3 m + 2 m along the path
    _, debug = pursuit.step(_plan(plan=plan), 3.0, 1)
    assert debug.angle == pytest.approx(math.degrees(math.atan2(2.0, 3.0)) / 90)  # right
    far = CollisionAwareController(ControllerConfig(preview_m=50.0))
    assert far.preview_point(plan, 1)[0] == T - 1  # the plan is shorter: its last point
    with pytest.raises(ValueError, match="preview_m"):
        ControllerConfig(preview_m=-1.0)


def test_drives_from_a_model_output():
    model = InteractionNet(TINY).eval()
    batch, targets = synthetic_batch(TINY, batch_size=2, num_points=1500, num_vehicles=3)
    with torch.no_grad():
        out, _ = model(batch, targets)  # eval mode: the nearest ground-truth vehicles
    inp = PlanForControl.from_output(out, index=1)
    assert inp.plan.shape == (TINY.num_waypoints, 2)
    assert inp.others_future.shape == (3, TINY.num_waypoints, 2)
    np.testing.assert_allclose(inp.others_size, targets.agent_size[1].numpy()[out.others_source[1]])
    assert 0.0 <= inp.stop_probability <= 1.0
    control, debug = CollisionAwareController().step(inp, float(batch.speed[1]), 3)
    validate_control(control)
    assert isinstance(debug.stop_reason, StopReason)
    with torch.no_grad():
        out, _ = model(batch, run_jpp=False)
    with pytest.raises(ValueError):
        PlanForControl.from_output(out)


def test_a_pedestrian_in_the_path_stops_and_one_on_the_kerb_does_not():
    ctrl = CollisionAwareController()
    ahead = dataclasses.replace(_plan(), pedestrians=np.array([[12.0, 0.5, 1.5, 0.8, 0.8]]))
    control, debug = ctrl.step(ahead, 3.0, 3)
    assert debug.stop_reason is StopReason.PEDESTRIAN and control.brake == 1.0
    # Step 4: ego centre at 10 m, its front (12.45 m) meets the inflated pedestrian (11.1 m).
    assert debug.pedestrian_step == 4
    kerb = dataclasses.replace(_plan(), pedestrians=np.array([[12.0, 4.0, 1.5, 0.8, 0.8]]))
    _, debug = CollisionAwareController().step(kerb, 3.0, 3)
    assert debug.stop_reason is StopReason.NONE and debug.pedestrian_step == -1
    off = CollisionAwareController(ControllerConfig(check_pedestrians=False))
    assert off.step(ahead, 3.0, 3)[1].stop_reason is StopReason.NONE


APPROACH = ControllerConfig(approach_decel=2.0)  # buffer 2 m, tolerance 0.5 m/s


@pytest.mark.parametrize("ahead, speed, command, cap, reason", [
    # Boxes 4.9 + 0.4 and 4.5 + 0.4 long meet at a centre distance under 5.1 m.
    # 30 m ahead: first hit at x = 26 (index 12), last clear waypoint x = 24, room 22 m.
    (30.0, 3.0, 0, math.sqrt(2 * 2.0 * 22.0), StopReason.NONE),
    (30.0, 10.0, 0, math.sqrt(2 * 2.0 * 22.0), StopReason.COLLISION),  # too fast: brake
    # 15 m ahead: first hit at x = 10 (index 4), last clear x = 8, room 6 m: the cap (4.90
    # m/s) is below the plan's 6.4 m/s and above the ego's 4 m/s, so it drives at the cap.
    (15.0, 4.0, 0, math.sqrt(2 * 2.0 * 6.0), StopReason.NONE),
    # 6 m ahead: the first waypoint already hits, no room: stop.
    (6.0, 0.0, 0, 0.0, StopReason.COLLISION),
])
def test_approach_caps_the_speed_before_a_standing_car(ahead, speed, command, cap, reason):
    parked = np.tile([[ahead, 0.0]], (T, 1))
    plan = _plan([parked], [(ahead, 0.0, 0.0)])
    control, debug = CollisionAwareController(APPROACH).step(plan, speed, command)
    assert debug.collision_with == 0 and debug.speed_cap == pytest.approx(cap)
    assert debug.stop_reason is reason
    assert debug.desired_speed == pytest.approx(min(2.0 * HZ * 0.8, cap))
    if reason is StopReason.NONE:
        assert control.brake == 0.0 and control.throttle > 0.0
    else:
        assert control.brake == 1.0 and control.throttle == 0.0
    # The paper's rule (the default) stops for every one of them.
    _, paper = CollisionAwareController().step(plan, speed, command)
    assert paper.stop_reason is StopReason.COLLISION and math.isinf(paper.speed_cap)


def test_approach_closes_up_to_a_standing_car_and_stops_short_of_it():
    # Drive the controller's speed against a car standing 40 m ahead with a simple
    # kinematic ego: it must close up and stop between the buffer and the car.
    ctrl, x, v, dt = CollisionAwareController(APPROACH), 0.0, 0.0, 0.05
    brake = 8.0  # m/s^2 at brake = 1 (harness EgoParams.max_brake_decel)
    for _ in range(int(40 / dt)):
        car = 40.0 - x
        plan = _plan([np.tile([[car, 0.0]], (T, 1))], [(car, 0.0, 0.0)])
        control, _ = ctrl.step(plan, v, 0)
        v = max(0.0, v + (4.0 * control.throttle - brake * control.brake) * dt)
        x += v * dt
    gap = 40.0 - x - (4.9 + 4.5) / 2  # bumper to bumper, m
    assert v == 0.0 and 0.4 < gap < 0.4 + 2.0 + 2 * 2.0  # margins < gap < margins + buffer + step


def test_controller_config_checks_its_approach_fields():
    from agents.interactionnet.controller_config import controller_config

    assert controller_config({"approach_decel": 2}).approach_decel == 2.0
    assert controller_config({"collision_steps": 12}).collision_steps == 12
    # tuples from JSON lists, as --set reads them (config_overrides)
    assert controller_config({"curvature_window": [1, 19]}).curvature_window == (1, 19)
    ratio = controller_config({"speed_ratio": [1, 1, 1, 0.5, 1, 1]}).speed_ratio
    assert ratio == (1.0, 1.0, 1.0, 0.5, 1.0, 1.0) and all(type(r) is float for r in ratio)
    for fields, words in [({"approach_decel": -1.0}, "must be >= 0"),
                          ({"curvature_window": [1]}, "must be a list of 2 numbers"),
                          ({"curvature_window": 3}, "must be a list of 2 numbers"),
                          ({"aim_index": [4, 4, 4, 3.5, 6, 6]}, "aim_index must be an int"),
                          ({"collision_steps": 1.5}, "must be an int"),
                          ({"check_pedestrians": 1}, "must be a bool"),
                          ({"turn": 1.0}, "no numeric field 'turn'"),
                          ({"nope": 1.0}, "no numeric field 'nope'")]:
        with pytest.raises(ValueError, match=words):
            controller_config(fields)


def test_point_check_is_lavs_time_aligned_radius():
    """LAV's rule (point_check): static others within 1.0 m, moving ones within 2.5 m of the
    plan's point at the same step. A car parked at the kerb 2.8 m right of a plan that ends
    0.6 m right meets the inflated boxes (a 2.0 m wide car needs a 2.45 m centre gap) but
    not LAV's radius."""
    lean = np.stack([SPEED * STEPS, np.linspace(0.03, 0.6, T)], -1)  # drifts 0.6 m right
    kerb = np.tile([[30.0, 2.8]], (T, 1))
    plan = _plan([kerb], [(30.0, 2.8, 0.0)], plan=lean)
    points = CollisionAwareController(ControllerConfig(point_check=True))
    assert CollisionAwareController().step(plan, 7.0, 3)[1].stop_reason is StopReason.COLLISION
    assert points.step(plan, 7.0, 3)[1].stop_reason is StopReason.NONE
    # Standing in the lane, 0.4 m past the plan's waypoint index 7 at (16, 0): a hit there
    # (the neighbours at 14 and 18 m lie 2.4 and 1.6 m away, outside the 1.0 m radius).
    in_lane = np.tile([[16.4, 0.0]], (T, 1))
    _, debug = points.step(_plan([in_lane], [(16.4, 0.0, 0.0)]), 7.0, 3)
    assert debug.stop_reason is StopReason.COLLISION and debug.collision_step == 7
    # Moving: 2.5 m. A car 2.4 m to the side at the ego's own pace hits; 2.6 m does not.
    for side, reason in ((2.4, StopReason.COLLISION), (2.6, StopReason.NONE)):
        beside = np.stack([SPEED * STEPS, np.full(T, side)], -1)
        _, debug = points.step(_plan([beside], [(0.0, side, 0.0)]), 7.0, 3)
        assert debug.stop_reason is reason
    with pytest.raises(ValueError, match="point_static_m"):
        ControllerConfig(point_static_m=-1.0)


def test_stuck_rule_is_off_by_default():
    ctl = CollisionAwareController()
    for _ in range(2000):  # 100 s standing for a red light
        control, debug = ctl.step(_plan(stop=0.9), 0.0, 3)
        assert control.brake == 1.0 and control.throttle == 0.0 and not debug.forced


def test_stuck_rule_is_lavs_forced_start():
    """600 ticks (30 s at 20 Hz) below 0.1 m/s, then throttle >= 0.4 and no brake until the
    ego moves, 20 ticks counted from its last tick standing; moving resets the count."""
    ctl = CollisionAwareController(ControllerConfig(stuck_ticks=600))
    forced = [ctl.step(_plan(stop=0.9), 0.0, 3) for _ in range(599)]
    assert all(c.brake == 1.0 and not d.forced for c, d in forced)
    control, debug = ctl.step(_plan(stop=0.9), 0.0, 3)  # the 600th tick standing
    assert debug.forced and debug.stop_reason is StopReason.TRAFFIC
    assert control.brake == 0.0 and control.throttle == pytest.approx(0.4)
    for _ in range(50):  # still standing: the start goes on
        assert ctl.step(_plan(stop=0.9), 0.05, 3)[1].forced
    ticks = [ctl.step(_plan(stop=0.9), 1.0, 3)[1].forced for _ in range(25)]  # it moves
    assert ticks == [True] * 19 + [False] * 6
    assert not ctl.step(_plan(stop=0.9), 0.0, 3)[1].forced  # the count starts again
    # a throttle above the floor is kept (a stationary plan has none: 0.4)
    ctl = CollisionAwareController(ControllerConfig(stuck_ticks=1, force_throttle=0.0))
    control, debug = ctl.step(_plan(), 0.0, 3)
    assert debug.forced and control.throttle > 0.0 and control.brake == 0.0


def test_stuck_rule_fields_are_checked():
    from agents.interactionnet.controller_config import controller_config

    assert controller_config({"stuck_ticks": 600}).stuck_ticks == 600
    for fields in ({"stuck_ticks": -1}, {"force_throttle": 1.5}, {"force_ticks": -2}):
        with pytest.raises(ValueError, match="stuck_ticks and force_ticks"):
            controller_config(fields)


def test_headings_hold_the_last_moving_step():
    # car 0: stands (yaw0 kept), moves +y (90 deg), stands again (kept), moves -x (180 deg);
    # car 1: moves +x at once, then short steps below min_step keep 0
    path = np.array([[[0, 0], [0, 0.05], [0, 1.05], [0, 1.1], [-1, 1.1]],
                     [[0, 0], [2, 0], [2.05, 0.05], [2.1, 0.0], [2.1, 0.05]]], float)
    yaw = _headings(path, np.array([0.3, -1.0]), min_step=0.1)  # (2, 4)
    np.testing.assert_allclose(yaw, [[0.3, math.pi / 2, math.pi / 2, math.pi],
                                     [0.0, 0.0, 0.0, 0.0]])
    assert _headings(path[:, :1], np.array([0.3, -1.0]), 0.1).shape == (2, 0)
