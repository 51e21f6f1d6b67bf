"""InteractionNetAgent: sensors, checkpoint errors, the light classifier, closed-loop ticks."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from agents.api import Track, validate_predictions
from agents.interactionnet import checkpoint as ckpt
from agents.interactionnet.agent import (
    DEFAULT_DET_MIN_SCORE,
    InteractionNetAgent,
    _to_ego,
    _to_world,
)
from agents.interactionnet.config import with_sweeps
from agents.interactionnet.controller import ControllerConfig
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
    conf.write_text(json.dumps({"routes": [], "checkpoint": "missing.pt"}))
    with pytest.raises(ckpt.CheckpointError, match=r"lidar_points_per_second; got \[.routes.\]"):
        InteractionNetAgent.validate_setup(str(conf))


def test_each_ablation_agent_loads_its_own_shipped_checkpoint(tmp_path):
    from agents.registry import resolve_agent

    for suffix in ("", "-I", "-II", "-III"):
        cls = resolve_agent(f"interactionnet{suffix}")
        assert cls.default_checkpoint.name == f"cpu{suffix}.pt"
        meta = ckpt.check_model(cls.default_checkpoint)  # shipped, and holds that variant
        assert meta["config"]["name"] == f"cpu{suffix}"
        assert meta["config"]["use_local_transformer"] == (suffix in ("", "-II"))
        assert meta["config"]["use_global_transformer"] == (suffix in ("", "-I"))
    conf = tmp_path / "agent.json"  # a config without a checkpoint keeps the class default
    conf.write_text(json.dumps({"checkpoint": "missing.pt"}))
    with pytest.raises(ckpt.CheckpointError, match="missing.pt does not exist"):
        resolve_agent("interactionnet-II").validate_setup(str(conf))
    conf.write_text(json.dumps({"threads": 1}))
    resolve_agent("interactionnet-II").validate_setup(str(conf))


def test_the_agent_drives_with_the_command_rule_of_its_training_data(tiny, tmp_path):
    from agents.interactionnet.navigation import NavigatorConfig

    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(tiny, tmp_path / "plain.pt")))  # no manifest: the default
    assert agent.navigator_config == NavigatorConfig()
    for name, navigator in (("held.pt", {"hold_turns": True}), ("bad.pt", {"reach": 4})):
        ckpt.save(tmp_path / name, {"config": ckpt.config_to_dict(tiny),
                                    "model": InteractionNet(tiny).state_dict(),
                                    "manifest": {"navigator": navigator}})
    agent = InteractionNetAgent()
    agent.setup(str(tmp_path / "held.pt"))
    assert agent.navigator_config == NavigatorConfig(hold_turns=True)
    with pytest.raises(ckpt.CheckpointError, match=r"unknown navigator settings \['reach'\]"):
        InteractionNetAgent().setup(str(tmp_path / "bad.pt"))
    # the agent config's "navigator" replaces the card's fields it names, and only those
    conf = tmp_path / "agent.json"
    for name, fields, want in (
            ("held.pt", {"hold_turns": False}, NavigatorConfig()),
            ("plain.pt", {"hold_turns": True}, NavigatorConfig(hold_turns=True)),
            ("held.pt", {"reach_m": 10}, NavigatorConfig(reach_m=10.0, hold_turns=True))):
        conf.write_text(json.dumps({"checkpoint": name, "navigator": fields}))
        agent = InteractionNetAgent()
        agent.setup(str(conf))
        assert agent.navigator_config == want


def test_agent_config_sets_floors_and_threads(tiny, tmp_path):
    model = _save_tiny(tiny, tmp_path / "m.pt")
    path = tmp_path / "agent.json"
    path.write_text(json.dumps({"checkpoint": "m.pt", "det_min_score": 0.25, "threads": 1}))
    agent = InteractionNetAgent()
    agent.setup(str(path))
    assert agent.config.det_min_score == (0.25, 0.25) and torch.get_num_threads() == 1
    assert agent.controller.config == ControllerConfig()
    agent = InteractionNetAgent()
    agent.setup(str(model))  # a bare checkpoint: the defaults
    assert agent.config.det_min_score == DEFAULT_DET_MIN_SCORE
    path.write_text(json.dumps({"checkpoint": "m.pt", "controller": {"approach_decel": 2}}))
    agent = InteractionNetAgent()
    agent.setup(str(path))
    assert agent.controller.config == ControllerConfig(approach_decel=2.0)


_FORK_AFTER_VALIDATE = """
import multiprocessing as mp, sys
import torch
from agents.interactionnet.agent import InteractionNetAgent
from agents.interactionnet import checkpoint as ckpt
{check}(sys.argv[1])
def child():
    x = torch.randn(8, 16, 64, 64)
    torch.nn.functional.conv2d(x, torch.randn(16, 16, 3, 3)).sum()
p = mp.get_context("fork").Process(target=child)
p.start(); p.join(60)
print("hung" if p.is_alive() else f"exit {{p.exitcode}}")
if p.is_alive():
    p.kill()
"""


@pytest.mark.parametrize("check, want", [
    ("InteractionNetAgent.validate_setup", "exit 0"),
    # the control: a real load in the parent leaves OpenMP locks behind (when torch has
    # more than one thread), so the forked child hangs; ib-eval's workers are such children
    pytest.param("ckpt.load_model", "hung", marks=[pytest.mark.slow, pytest.mark.skipif(
        torch.get_num_threads() < 2, reason="one torch thread: no OpenMP pool to inherit")]),
])
def test_validate_setup_leaves_forked_workers_usable(tmp_path, check, want):
    import subprocess
    import sys

    from agents.interactionnet.config import CPU

    path = tmp_path / "cpu.pt"
    ckpt.save(path, {"config": ckpt.config_to_dict(CPU), "model": InteractionNet(CPU).state_dict()})
    out = subprocess.run([sys.executable, "-c", _FORK_AFTER_VALIDATE.format(check=check),
                          str(path)], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip().splitlines()[-1] == want, out.stderr[-500:]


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
    agent.setup(str(_save_tiny(with_sweeps(tiny, 3), tmp_path / "m.pt")))  # LAV's 3 slices
    world = World()
    state = world.reset(route, route.seed)
    rig = SensorRig(agent.sensors(), world.map, route.weather, route.daytime, route.seed)
    plan = world_plan(world.route)
    gps = gps_plan(plan, lambda x, y, z: dict(zip(("lat", "lon", "z"), world_to_gnss(x, y, z))))
    agent.set_global_plan(gps, plan)
    published, image_frames, bev_calls, lidar_frames = [], [], [], []
    agent.model.bev_head.register_forward_hook(lambda *a: bev_calls.append(1))
    for _ in range(4):
        data = rig.render(state)
        image_frames.append(data["rgb_front"][0])
        lidar_frames.append(data["lidar"][0])
        control = agent.run_step(data, state.t)
        validate_control(control)
        assert agent.target is not None and agent.target.shape == (2,)  # world, for probes
        if agent.predictions is not None:
            published.append(validate_predictions(agent.predictions))
            agent.predictions = None
        state = world.step(control)
    assert len(agent.model_ms) == 2  # model every 2 ticks, controller every tick
    assert not bev_calls  # the BEV map is a training head: driving skips it
    # The cameras render at the model's rate (sensor_tick 0.1 s): each image serves 2 ticks.
    assert image_frames[0] == image_frames[1] != image_frames[2] == image_frames[3]
    # Each new 10 Hz sweep is kept once for the later time slices.
    assert [k.frame for k in agent.sweeps.kept] == sorted(set(lidar_frames))
    assert len(agent.sweeps.kept) == 2
    assert len(published) == 2
    for preds in published:
        assert all(k < 0 for k in preds)
        for times, xy in preds.values():
            assert times.shape == (tiny.num_waypoints,) and np.isfinite(xy).all()


class _StraightModel(torch.nn.Module):
    """Stands in for the network: 5 m/s straight ahead, one vehicle crossing or not."""

    def __init__(self, config, crossing: bool):
        super().__init__()
        self.config, self.crossing = config, crossing

    def forward(self, batch, run_bev_seg=True):
        from types import SimpleNamespace

        t = self.config.num_waypoints
        steps = torch.arange(1, t + 1, dtype=torch.float32) / self.config.waypoint_hz
        plan = torch.stack([5.0 * steps, torch.zeros(t)], -1)[None]  # (1, T, 2)
        if self.crossing:  # from 10 m to the right, driving left across the plan at 4 m/s
            other = torch.stack([torch.full((t,), 10.0), 10.0 - 4.0 * steps], -1)
            pose = torch.tensor([[[10.0, 10.0, -np.pi / 2]]])
        else:  # 4 m to the right, parallel, same speed
            other = torch.stack([5.0 * steps, torch.full((t,), 4.0)], -1)
            pose = torch.tensor([[[0.0, 4.0, 0.0]]])
        jpp = SimpleNamespace(ego_plan=plan, others_future=other[None, None],
                              others_pose=pose, others_valid=torch.ones(1, 1, dtype=torch.bool))
        det = SimpleNamespace(valid=torch.zeros(1, 0, dtype=torch.bool),
                              classes=torch.zeros(1, 0, dtype=torch.long),
                              boxes=torch.zeros(1, 0, 5))
        out = SimpleNamespace(jpp=jpp, stop_logit=torch.tensor([-9.0]), detections=det,
                              others_size=torch.tensor([[[4.5, 2.0]]]))
        return out, None


def _one_tick_north(agent):
    """One ``run_step`` with the ego at world (100, 50) facing north on a route straight north,
    speed 1 m/s, black images on every declared camera; returns the control."""
    from agents.api import Location, Rotation, Transform
    from harness.sensors.gnss import world_to_gnss
    from harness.sensors.imu import compass

    pts = [(100.0, 50.0 + 10 * k) for k in range(20)]
    gps = [(dict(zip(("lat", "lon", "z"), world_to_gnss(x, y, 0.0))), 4) for x, y in pts]
    agent.set_global_plan(gps, [(Transform(Location(x, y), Rotation(yaw=90.0)), 4)
                                for x, y in pts])
    lat, lon, alt = world_to_gnss(100.0, 50.0, 2.4)
    data = {"gps": (0, np.array([lat, lon, alt])),
            "imu": (0, np.array([0, 0, 9.81, 0, 0, 0, compass(np.pi / 2)])),
            "speed": (0, {"speed": 1.0}), "lidar": (0, np.zeros((10, 4), np.float32))}
    for s in agent.sensors():
        if s["type"] == "sensor.camera.rgb":
            data[s["id"]] = (0, np.zeros((s["height"], s["width"], 3), np.uint8))
    return agent.run_step(data, 10.0)


@pytest.mark.parametrize("crossing", [False, True])
def test_wrapper_turns_a_plan_into_control_and_world_predictions(tiny, tmp_path, crossing):
    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(tiny, tmp_path / "m.pt")))
    agent.model = _StraightModel(tiny, crossing)
    control = _one_tick_north(agent)
    if crossing:  # the crossing vehicle's predicted box meets the plan: forced stop
        assert control.brake == 1.0 and control.throttle == 0.0
        assert agent.last_debug.stop_reason.value == "collision"
    else:
        assert control.throttle > 0.0 and control.brake == 0.0 and abs(control.steer) < 0.05
    (times, xy), = validate_predictions(agent.predictions).values()
    np.testing.assert_allclose(times, 10.0 + np.arange(1, tiny.num_waypoints + 1) / 4.0)
    # Ego frame (x forward = north, y right = east) -> world: the parallel car's first
    # point (1.25, 4) is 4 m east, the crossing car's (10, 9) 9 m east and 10 m north.
    first = [104.0, 51.25] if not crossing else [109.0, 60.0]
    np.testing.assert_allclose(xy[0], first, atol=1e-3)
    np.testing.assert_allclose(agent.plan[-1], [100.0, 50.0 + 5.0 * tiny.num_waypoints / 4],
                               atol=1e-3)


def _lidar_data(agent, frame, cloud):
    data = {"lidar": (frame, np.asarray(cloud, np.float32))}
    for s in agent.sensors():
        if s["type"] == "sensor.camera.rgb":
            data[s["id"]] = (frame, np.zeros((s["height"], s["width"], 3), np.uint8))
    return data


def test_older_sweeps_reach_the_model_moved_to_now_and_time_coded(tiny, tmp_path):
    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(with_sweeps(tiny, 3), tmp_path / "m.pt")))  # 0.25 s apart
    mount_z = float(agent._lidar["z"])
    north = np.pi / 2  # the ego drives north (world +y): ego x forward = world +y
    # (frame, t s, ego y m, one sensor-frame point): a static world point seen from each pose
    sweeps = [(0, 0.0, 0.0, [10.0, 0.0, -1.0, 0.5]), (4, 0.2, 1.6, [20.0, 1.0, -1.0, 0.7]),
              (6, 0.3, 2.4, [5.0, 1.0, -1.0, 0.9]), (10, 0.5, 4.0, [3.0, 3.0, -1.0, 0.2])]
    for frame, t, y, point in sweeps:
        data = _lidar_data(agent, frame, [point])
        pose = np.array([0.0, y, north])
        agent.sweeps.add(frame, t, pose, agent._lidar_ego(data, 10.0))
    x = agent._model_input(data, 0, np.zeros(2), 1.0, pose)
    assert x.points.shape == (3, 7)  # 0.25 s: the 0.2 and 0.3 s old sweeps tie, the older wins
    np.testing.assert_allclose(x.points.numpy(), [
        [3.0, 3.0, mount_z - 1.0, 0.2, 1, 0, 0],  # now
        [20.0 - 2.4, 1.0, mount_z - 1.0, 0.7, 0, 1, 0],  # 0.3 s old: 2.4 m driven since
        [10.0 - 4.0, 0.0, mount_z - 1.0, 0.5, 0, 0, 1]], atol=1e-5)  # 0.5 s old: 4 m


def test_lidar_points_reach_the_model_in_the_ego_frame_and_inside_the_grid(tiny, tmp_path):
    agent = InteractionNetAgent()
    agent.setup(str(_save_tiny(tiny, tmp_path / "m.pt")))
    mount_z = float(agent._lidar["z"])  # the LiDAR sits above the ego origin, not rotated
    (x0, x1), (y0, y1) = tiny.x_range, tiny.y_range
    # sensor-frame points: inside, on the lower edges (kept), on the upper edges (dropped)
    cloud = np.array([[1.0, 2.0, -1.0, 0.5], [x0, y0, 0.0, 0.25], [x1, 0.0, 0.0, 1.0],
                      [0.0, y1, 0.0, 1.0], [x0 - 1.0, 0.0, 0.0, 1.0]], np.float32)
    data = {"lidar": (0, cloud)}
    for s in agent.sensors():
        if s["type"] == "sensor.camera.rgb":
            data[s["id"]] = (0, np.zeros((s["height"], s["width"], 3), np.uint8))
    x = agent._model_input(data, 0, np.zeros(2), 1.0, np.zeros(3))
    assert x.points.dtype == torch.float32 and x.points.shape == (2, tiny.lidar_raw_dim)
    np.testing.assert_allclose(x.points.numpy(), [[1.0, 2.0, mount_z - 1.0, 0.5],
                                                  [x0, y0, mount_z, 0.25]], atol=1e-6)
    assert x.point_batch.tolist() == [0, 0]


@pytest.mark.parametrize("bias, brakes", [(10.0, True), (-10.0, False)])
def test_a_light_classifier_reads_the_telephoto_and_replaces_the_stop_head(tiny, tmp_path, bias,
                                                                           brakes):
    from agents.interactionnet.light import LightClassifier, save_light

    light = LightClassifier()
    with torch.no_grad():  # a constant classifier: p = sigmoid(bias)
        light.head[-1].weight.zero_()
        light.head[-1].bias.fill_(bias)
    save_light(tmp_path / "light.pt", light, {})
    _save_tiny(tiny, tmp_path / "m.pt")
    conf = tmp_path / "agent.json"
    conf.write_text(json.dumps({"checkpoint": "m.pt", "light_checkpoint": "light.pt"}))
    InteractionNetAgent.validate_setup(str(conf))
    agent = InteractionNetAgent()
    agent.setup(str(conf))
    agent.model = _StraightModel(tiny, False)
    tel = [s for s in agent.sensors() if s["id"] == "tel_rgb"]
    assert [(s["width"], s["height"], s["fov"]) for s in tel] == [(480, 288, 40.0)]
    assert len(agent._rgb_ids) == 3 and agent.projections.shape[0] == 3
    control = _one_tick_north(agent)
    assert agent.light_p == pytest.approx(float(torch.sigmoid(torch.tensor(bias))))
    if brakes:
        assert control.brake == 1.0 and agent.last_debug.stop_reason.value == "traffic"
    else:
        assert control.throttle > 0.0 and control.brake == 0.0
    (tmp_path / "light.pt").write_bytes(b"\x00")
    with pytest.raises(ckpt.CheckpointError, match="light classifier"):
        InteractionNetAgent.validate_setup(str(conf))
