"""The sensors the agent declares: they render at the model's rate (and skipping the unread
LiDAR sweeps changes nothing the agent does), and at the sizes its settings ask for."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.agent import InteractionNetAgent
from agents.interactionnet.config import with_sweeps
from agents.interactionnet.model import InteractionNet
from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode
from harness.sensors.lidar import LidarModel
from routes import load_suite


class LidarAtItsOwnRate(InteractionNetAgent):
    """The shipped agent with its LiDAR left at 10 Hz whatever the model's rate (the
    declarations before the LiDAR followed the model), loaded by path in the test below."""

    def sensors(self) -> list[dict]:
        specs = super().sensors()
        for s in specs:
            if s["type"] == "sensor.lidar.ray_cast":
                s.pop("sensor_tick", None)
        return specs


def _ticks(agent: InteractionNetAgent) -> dict[str, float | None]:
    return {s["type"]: s.get("sensor_tick") for s in agent.sensors()
            if s["type"] in ("sensor.camera.rgb", "sensor.lidar.ray_cast")}


def _setup(tmp_path: Path, config, model_every: int) -> InteractionNetAgent:
    pt = tmp_path / "m.pt"
    ckpt.save(pt, {"config": ckpt.config_to_dict(config),
                   "model": InteractionNet(config).state_dict()})
    conf = tmp_path / "agent.json"
    conf.write_text(json.dumps({"checkpoint": str(pt), "model_every": model_every}))
    agent = InteractionNetAgent()
    agent.setup(str(conf))
    return agent


def test_the_lidar_follows_the_model_when_it_reads_one_sweep(tiny, tmp_path):
    assert _ticks(_setup(tmp_path, tiny, 2)) == {"sensor.camera.rgb": 0.1,
                                                 "sensor.lidar.ray_cast": 0.1}
    assert _ticks(_setup(tmp_path, tiny, 4)) == {"sensor.camera.rgb": 0.2,
                                                 "sensor.lidar.ray_cast": 0.2}
    # with time slices the agent keeps every 10 Hz sweep, so the LiDAR keeps its rate
    assert _ticks(_setup(tmp_path, with_sweeps(tiny, 3), 4)) == {
        "sensor.camera.rgb": 0.2, "sensor.lidar.ray_cast": None}


def test_skipping_the_unread_sweeps_changes_no_record(monkeypatch, tmp_path):
    """At 5 Hz the shipped agent drives the same 6 s record, down to the ADE samples, with the
    LiDAR at 5 Hz as at 10 Hz, and half the sweeps are never cast."""
    conf = tmp_path / "every4.json"
    conf.write_text(json.dumps({"model_every": 4}))
    sweeps = []
    inner = LidarModel.sweep
    monkeypatch.setattr(LidarModel, "sweep", lambda *a, **k: sweeps.append(1) or inner(*a, **k))
    route = load_suite("smoke").routes[0]
    records = []
    for agent in ("interactionnet", f"{Path(__file__).resolve()}:LidarAtItsOwnRate"):
        sweeps.clear()
        cfg = EpisodeConfig(agent=agent, agent_config=str(conf), profile="lb1", max_game_s=6.0)
        r = run_episode(EpisodeTask(0, 0, route), cfg)
        records.append((r.reproducible_part(), len(sweeps)))
    (following, n_following), (own_rate, n_own) = records
    assert following.duration_game_s == pytest.approx(6.0, abs=0.1)
    assert following.extras["summary"]["n_predictions"] > 0
    assert (n_following, n_own) == (30, 60)  # 6 game s at 5 Hz and at 10 Hz
    assert following == own_rate


def test_the_shipped_agent_drives_with_smaller_sensors(tmp_path):
    """128 x 64 cameras and a 150,000 points/s LiDAR reach the shipped model, which drives."""
    conf = tmp_path / "small.json"
    conf.write_text(json.dumps({"camera_size": [128, 64], "lidar_points_per_second": 150000}))
    shapes = []
    inner = InteractionNetAgent._model_input

    def model_input(self, input_data, *args):
        shapes.append(tuple(np.asarray(input_data["rgb_front"][1]).shape))
        return inner(self, input_data, *args)

    route = load_suite("smoke").routes[0]
    cfg = EpisodeConfig(agent="interactionnet", agent_config=str(conf), profile="lb1",
                        max_game_s=2.0)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(InteractionNetAgent, "_model_input", model_input)
        r = run_episode(EpisodeTask(0, 0, route), cfg)
    assert r.duration_game_s == pytest.approx(2.0, abs=0.1)  # the safety stop at the cut
    assert shapes and set(shapes) == {(64, 128, 3)} and len(shapes) == 20  # 10 Hz for 2 s
