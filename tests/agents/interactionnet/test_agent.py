"""InteractionNetAgent: sensors, checkpoint errors, a few closed-loop ticks in the World."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from agents.api import Track, validate_predictions
from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.agent import InteractionNetAgent, _to_ego, _to_world
from agents.interactionnet.model import InteractionNet
from agents.interactionnet.navigation import compass_to_yaw, to_ego
from harness.world.control import validate_control


def _save_tiny(tiny, path):
    model = InteractionNet(tiny)
    ckpt.save(path, {"config": ckpt.config_to_dict(tiny), "model": model.state_dict()})
    return path


def test_declares_only_sensors_and_the_paper_cameras(tiny, tmp_path):
    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(tiny, tmp_path / "m.pt")))
    assert agent.track is Track.SENSORS
    kinds = sorted(s["type"] for s in agent.sensors())
    assert kinds.count("sensor.camera.rgb") == 3 and "sensor.lidar.ray_cast" in kinds
    assert {"sensor.other.gnss", "sensor.other.imu", "sensor.speedometer"} <= set(kinds)
    assert all("privileged" not in k and "semantic" not in k for k in kinds)
    yaws = sorted(s["yaw"] for s in agent.sensors() if s["type"] == "sensor.camera.rgb")
    assert yaws == [-60.0, 0.0, 60.0]


def test_missing_or_corrupt_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(ckpt.CheckpointError, match="does not exist"):
        InteractionNetAgent().setup(str(tmp_path / "none.pt"))
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00" * 100)
    with pytest.raises(ckpt.CheckpointError, match="corrupt"):
        InteractionNetAgent.validate_setup(str(bad))
    torch.save({"model": {}}, tmp_path / "other.pt")
    with pytest.raises(ckpt.CheckpointError, match="not an InteractionNet"):
        InteractionNetAgent().setup(str(tmp_path / "other.pt"))
    conf = tmp_path / "agent.json"
    conf.write_text(json.dumps({"checkpoint": "missing.pt"}))
    with pytest.raises(ckpt.CheckpointError, match="missing.pt does not exist"):
        InteractionNetAgent().setup(str(conf))


def test_frames_round_trip():
    pose = np.array([3.0, -2.0, 0.7])
    xy = np.array([[5.0, 1.0], [-2.0, 4.0]])
    np.testing.assert_allclose(_to_ego(_to_world(xy, pose), pose), xy, atol=1e-12)
    np.testing.assert_allclose(to_ego(_to_world(xy, pose)[0], pose[:2], pose[2]), xy[0])
    assert compass_to_yaw(0.0) == pytest.approx(np.pi / 2)  # facing north = world +y


def test_a_few_ticks_in_the_world(tiny, tmp_path):
    from harness.runner.plan import gps_plan, world_plan
    from harness.sensors.gnss import world_to_gnss
    from harness.sensors.rig import SensorRig
    from harness.world.world import World
    from routes import load_suite

    route = load_suite("smoke").routes[0]
    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(tiny, tmp_path / "m.pt")))
    world = World()
    state = world.reset(route, route.seed)
    rig = SensorRig(agent.sensors(), world.map, route.weather, route.daytime, route.seed)
    plan = world_plan(world.route)
    gps = gps_plan(plan, lambda x, y, z: dict(zip(("lat", "lon", "z"), world_to_gnss(x, y, z))))
    agent.set_global_plan(gps, plan)
    published = []
    for _ in range(4):
        control = agent.run_step(rig.render(state), state.t)
        validate_control(control)
        if agent.predictions is not None:
            published.append(validate_predictions(agent.predictions))
            agent.predictions = None
        state = world.step(control)
    assert len(agent.model_ms) == 2  # model every 2 ticks, controller every tick
    assert len(published) == 2
    for preds in published:
        assert all(k < 0 for k in preds)
        for times, xy in preds.values():
            assert times.shape == (tiny.num_waypoints,) and np.isfinite(xy).all()
