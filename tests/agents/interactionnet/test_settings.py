"""The agent's settings (``--agent-config``): values checked, every shipped config loads."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.agent import InteractionNetAgent
from agents.interactionnet.controller_config import ControllerConfig
from agents.interactionnet.settings import _resolve_config


@pytest.mark.parametrize("conf, words", [
    ({"model_every": 0}, "model_every must be an int >= 1"),
    ({"threads": 1.5}, "threads must be an int >= 1"),
    ({"det_min_score": [0.4]}, "det_min_score must be"),
    ({"det_min_score": 1.5}, "det_min_score must be"),
    ({"controller": [1]}, "controller must be an object"),
    ({"controller": {"approach_decel": -2.0}}, "controller: ControllerConfig.approach_decel"),
    ({"controller": {"margin": 1.0}}, "controller: ControllerConfig has no numeric field"),
    ({"navigator": [1]}, "navigator: must be an object of NavigatorConfig fields"),
    ({"navigator": {"hold": True}}, "navigator: unknown field 'hold'"),
    ({"navigator": {"hold_turns": 1}}, "navigator: hold_turns must be true or false"),
    ({"navigator": {"reach_m": 0}}, "navigator: reach_m must be a number > 0"),
    ({"navigator": {"window_m": True}}, "navigator: window_m must be a number > 0"),
    ({"navigator": {"hold_exit_m": -1}}, "navigator: hold_exit_m must be a number >= 0"),
    ({"camera_size": [320]}, "camera_size must be \\[width, height\\]"),
    ({"camera_size": [4, 4]}, "camera_size must be \\[width, height\\], ints in 8..4096"),
    ({"camera_size": "320x160"}, "camera_size must be"),
    ({"camera_size": [128.0, 64]}, "camera_size must be"),
    ({"lidar_points_per_second": 0}, "lidar_points_per_second must be a number in 1000"),
    ({"lidar_points_per_second": True}, "lidar_points_per_second must be"),
])
def test_agent_config_values_are_checked(tmp_path, conf, words):
    path = tmp_path / "agent.json"
    path.write_text(json.dumps(conf))
    with pytest.raises(ckpt.CheckpointError, match=words):
        InteractionNetAgent.validate_setup(str(path))


def test_every_shipped_agent_config_loads():
    shipped = sorted((Path(ckpt.__file__).parent / "configs").glob("*.json"))
    assert {p.name for p in shipped} >= {"approach.json", "approach-hold.json"}
    for path in shipped:
        InteractionNetAgent.validate_setup(str(path))
    by_name = {p.name: str(p) for p in shipped}
    held = _resolve_config(by_name["approach-hold.json"])
    assert held.navigator == (("hold_turns", True),)
    assert held.controller == ControllerConfig(approach_decel=2.0)
    points = _resolve_config(by_name["approach-hold-points.json"])
    assert points.controller == ControllerConfig(approach_decel=2.0, point_check=True)
    unstick = _resolve_config(by_name["unstick.json"])
    assert unstick.controller == ControllerConfig(stuck_ticks=600)
    light_pt = (Path(ckpt.__file__).parent / "checkpoints" / "light.pt").resolve()
    for name, decel in (("light.json", 0.0), ("approach-light.json", 2.0)):
        light = _resolve_config(by_name[name])
        assert light.light_checkpoint.resolve() == light_pt
        assert light.controller == ControllerConfig(approach_decel=decel)
    both = _resolve_config(by_name["nolight-approach-light.json"])
    assert both.light_checkpoint.resolve() == light_pt
    assert both.controller == ControllerConfig(approach_decel=2.0)
    assert both.checkpoint.resolve() == light_pt.with_name("cpu-nolight.pt")
    card = json.loads(both.checkpoint.with_suffix(".json").read_text())
    assert card["train"]["drop_light_stops"] is True
    five = _resolve_config(by_name["model-5hz.json"])
    assert five.model_every == 4 and five.checkpoint.resolve() == light_pt.with_name("cpu.pt")
    assert five.camera_size is None and five.lidar_points_per_second is None
    small = _resolve_config(by_name["model-5hz-small.json"])
    assert (small.model_every, small.camera_size, small.lidar_points_per_second) == (
        4, (128, 64), 150000.0)


def test_smaller_sensors_are_declared_and_project_as_the_rig_does(tiny, tmp_path):
    """Cameras declared at 128 x 64 (the rig's 2:1, the same 120 deg) give the model the same
    projections into its resized images as the rig's 320 x 160; the LiDAR takes the rate."""
    from agents.interactionnet.model import InteractionNet

    pt = tmp_path / "m.pt"
    ckpt.save(pt, {"config": ckpt.config_to_dict(tiny), "model": InteractionNet(tiny).state_dict()})
    agents = []
    for extra in ({}, {"camera_size": [128, 64], "lidar_points_per_second": 150000}):
        conf = tmp_path / "agent.json"
        conf.write_text(json.dumps({"checkpoint": str(pt), **extra}))
        agent = InteractionNetAgent()
        agent.setup(str(conf))
        agents.append(agent)
    rig, small = ({s["id"]: s for s in a.sensors()} for a in agents)
    assert [(small[i]["width"], small[i]["height"]) for i in agents[1]._rgb_ids] == [(128, 64)] * 3
    assert [(rig[i]["width"], rig[i]["height"]) for i in agents[0]._rgb_ids] == [(320, 160)] * 3
    assert small["lidar"]["points_per_second"] == 150000.0
    assert rig["lidar"]["points_per_second"] == 600000
    assert torch.allclose(agents[0].projections, agents[1].projections, atol=1e-4)
