"""scripts/interactionnet_stop_audit.py: a frame's class from the two collision checks."""

from __future__ import annotations

import importlib.util
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from agents.interactionnet.controller import CollisionAwareController, PlanForControl
from agents.interactionnet.controller_config import ControllerConfig, config_overrides

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "interactionnet_stop_audit.py"
_spec = importlib.util.spec_from_file_location("interactionnet_stop_audit", _PATH)
audit = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = audit
_spec.loader.exec_module(audit)

T = 20
STEPS = np.arange(1, T + 1) / 4.0  # s


def _scene(others: list[tuple[float, float, float]]) -> PlanForControl:
    """The ego plans 5 m/s straight ahead; each other is (x, y, speed along +x), m and m/s."""
    plan = np.stack([5.0 * STEPS, np.zeros(T)], -1)
    pose = np.array([[x, y, 0.0] for x, y, _ in others]).reshape(-1, 3)
    future = np.array([np.stack([x + v * STEPS, np.full(T, y)], -1) for x, y, v in others])
    return PlanForControl(plan=plan, others_future=future.reshape(-1, T, 2), others_pose=pose,
                          others_size=np.tile([[4.5, 2.0]], (len(others), 1)),
                          stop_probability=0.0)


@pytest.mark.parametrize("pred, gt, want", [
    ([(40.0, 0.0, 5.0)], [(40.0, 0.0, 5.0)], "clear"),  # a lead car at our speed
    ([(15.0, 0.0, 0.0)], [(15.0, 0.0, 0.0)], "true stop"),  # a real queue 15 m ahead
    ([(15.0, 0.0, 0.0)], [], "false stop, phantom"),  # nothing is there
    ([(15.0, 0.0, 0.0)], [(40.0, 4.0, 5.0)], "false stop, phantom"),  # the real one is far
    ([(15.0, 0.0, 0.0)], [(15.5, 0.0, 5.0)], "false stop, forecast"),  # it really drives on
    ([(15.0, 0.0, 5.0)], [(15.0, 0.0, 0.0)], "missed"),  # it really stands
])
def test_each_class(pred, gt, want):
    kind, step = audit.classify(CollisionAwareController(), _scene(pred), _scene(gt))
    assert kind == want
    assert (step >= 0) == want.endswith(("stop", "phantom", "forecast"))


def test_the_check_horizon_moves_a_late_conflict_to_clear():
    scene = _scene([(20.0, 0.0, 0.0)])  # the plan reaches it after about 3 s
    full = audit.classify(CollisionAwareController(), scene, scene)
    assert full[0] == "true stop" and full[1] >= 8
    short = CollisionAwareController(replace(ControllerConfig(),
                                             **config_overrides(["collision_steps=4"])))
    assert audit.classify(short, scene, scene) == ("clear", -1)


def test_overrides_name_real_fields_and_json_values():
    assert config_overrides(["collision_steps=10", "margin_moving=0.25"]) == {
        "collision_steps": 10, "margin_moving": 0.25}
    with pytest.raises(ValueError, match="no field 'nope'"):
        config_overrides(["nope=1"])
    with pytest.raises(ValueError, match="must be a JSON"):
        config_overrides(["margin_moving=abc"])
