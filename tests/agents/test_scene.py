"""Tests of agents/scene.py: view conversion and yaw-rate / acceleration estimates."""

from types import SimpleNamespace

import numpy as np
import pytest

from agents.scene import ActorHistory, EgoPose, HazardKind, Scene, hazard_kind, scene_from_view
from harness.world.state import ActorClass


def _objs(ids, x, yaw, speed, cls=None):
    n = len(ids)
    return SimpleNamespace(ids=np.array(ids), cls=np.array(cls or [0] * n), x=np.array(x, float),
                           y=np.zeros(n), yaw=np.array(yaw, float), speed=np.array(speed, float),
                           vx=np.array(speed, float) * np.cos(yaw),
                           vy=np.array(speed, float) * np.sin(yaw),
                           length=np.full(n, 4.8), width=np.full(n, 2.0))


def test_history_estimates_yaw_rate_accel_and_still_time():
    h = ActorHistory(accel_smoothing=1.0)
    ego = EgoPose(0.0, 0.0, 0.0, 0.0)
    h.update(Scene(0.0, ego, _objs([5, 7], [0, 10], [0.0, 3.1], [10.0, 0.0])))
    a = h.update(Scene(0.1, ego, _objs([7, 5, 9], [10, 1, 3], [-3.1, 0.05, 0.0],
                                       [0.0, 9.0, 2.0])))
    # id 5: yaw +0.05 rad and -1 m/s in 0.1 s; id 7 wraps across pi; id 9 is new.
    np.testing.assert_allclose(a.yaw_rate, [(2 * np.pi - 6.2) / 0.1, 0.5, 0.0], atol=1e-9)
    np.testing.assert_allclose(a.accel, [0.0, -8.0, 0.0])  # -10 m/s^2 clipped to -8
    np.testing.assert_allclose(a.still_for, [0.1, 0.0, 0.0])


def test_pedestrian_heading_follows_velocity():
    h = ActorHistory()
    o = _objs([1], [0.0], [0.0], [1.4], cls=[int(ActorClass.PEDESTRIAN)])
    o.vx, o.vy = np.array([0.0]), np.array([1.4])
    a = h.update(Scene(0.0, EgoPose(0, 0, 0, 0), o))
    assert a.yaw[0] == pytest.approx(np.pi / 2)


def test_scene_from_view_converts_hazard_to_front_bumper():
    ego = SimpleNamespace(x=1.0, y=2.0, yaw=0.3, speed=4.0, length=4.9, width=2.1,
                          lane_index=None)
    hz = SimpleNamespace(kind="stop_sign", id=3, state=None, distance=12.45)
    view = SimpleNamespace(ego=ego, objects=_objs([], [], [], []), hazard=hz)
    sc = scene_from_view(view, 7.0)
    assert sc.hazard.kind is HazardKind.STOP_SIGN and sc.hazard.distance == pytest.approx(10.0)
    assert hazard_kind("traffic_light") is HazardKind.TRAFFIC_LIGHT
    assert sc.t == 7.0 and sc.speed_limit is None
