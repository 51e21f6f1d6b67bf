"""ib/Route-v0 with declared sensors: spaces and check_env, agreement with a direct
SensorRig render of the same states, invalid declarations, determinism."""

import warnings
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from harness.env import STATE_KEY, RouteEnv, default_route
from harness.registration import ROUTE_ENV_ID, register_envs
from harness.sensors import SensorRig, SensorSpecError, default_interactionnet_sensors
from harness.sensors.semantic import N_CLASSES

COLUMNS = 180
"""Azimuth columns of the small LiDAR: points_per_second / (10 Hz * 16 channels)."""


def small_rig(extra=()) -> list[dict]:
    """The InteractionNet rig at 64x32 px with a 16-channel, 180-column LiDAR."""
    decls = default_interactionnet_sensors(width=64, height=32)
    for d in decls:
        if d["type"] == "sensor.lidar.ray_cast":
            d.update(channels=16, points_per_second=16 * 10 * COLUMNS)
    return decls + list(extra)


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and np.array_equal(a, b)


def _route():
    return replace(default_route(length_m=80.0), weather="SoftRain", daytime="Night")


def test_check_env_passes_with_the_small_interactionnet_rig_and_no_warnings():
    env = RouteEnv(sensors=small_rig())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    sp = env.observation_space
    assert set(sp.keys()) == {"rgb_left", "rgb_front", "rgb_right", "lidar", "gps", "imu",
                              "speed", STATE_KEY}
    assert sp["rgb_front"].shape == (32, 64, 3) and sp["rgb_front"].dtype == np.uint8
    assert sp["lidar"]["points"].shape == (16 * COLUMNS, 4)
    assert sp["lidar"]["count"].n == 16 * COLUMNS + 1
    assert sp["gps"].shape == (3,) and sp["imu"].shape == (7,) and sp["speed"].shape == (1,)
    assert sp[STATE_KEY] == RouteEnv().observation_space


def test_semantic_and_depth_cameras_get_their_spaces_through_gymnasium_make():
    cam = {"x": 1.3, "y": 0.0, "z": 2.3, "roll": 0.0, "pitch": 0.0, "yaw": 0.0,
           "width": 48, "height": 24, "fov": 90.0}
    extra = [{"type": "sensor.camera.semantic_segmentation", "id": "sem", **cam},
             {"type": "sensor.camera.depth", "id": "depth", **cam}]
    register_envs()
    env = gym.make(ROUTE_ENV_ID, sensors=extra)
    sem, depth = env.observation_space["sem"], env.observation_space["depth"]
    assert (sem.shape, sem.dtype, int(sem.high.max())) == ((24, 48), np.uint8, N_CLASSES - 1)
    assert (depth.shape, depth.dtype, float(depth.high.max())) == ((24, 48), np.float32, 1000.0)
    obs, _ = env.reset(seed=2)
    assert env.observation_space.contains(obs)
    assert obs["depth"].max() == 1000.0 and 0.0 < obs["depth"].min() < 1000.0  # sky and road
    env.close()


def test_observations_match_a_direct_rig_render_of_the_same_states():
    env = RouteEnv(_route(), sensors=small_rig())
    obs, info = env.reset(seed=7)
    seen = [(obs, info, env.state)]
    for _ in range(4):
        obs, *_, info = env.step(np.array([0.7, 0.05, 0.0], np.float32))
        seen.append((obs, info, env.state))
    # the rig takes the route's weather and daytime and the reset seed
    direct = SensorRig(small_rig(), env.world.map, "SoftRain", "Night", 7)
    other_seed = SensorRig(small_rig(), env.world.map, "SoftRain", "Night", 8)
    for k, (obs, info, state) in enumerate(seen):
        ref = direct.render(state)
        assert info["sensor_frames"] == {sid: f for sid, (f, _) in ref.items()}
        # 20 Hz ticks: cameras new every tick, the 10 Hz LiDAR every second tick
        assert info["sensor_frames"]["rgb_front"] == k
        assert info["sensor_frames"]["lidar"] == k - k % 2
        for sid in ("rgb_left", "rgb_front", "rgb_right", "gps", "imu"):
            assert np.array_equal(obs[sid], ref[sid][1]), sid
        pts, n = obs["lidar"]["points"], obs["lidar"]["count"]
        assert n == len(ref["lidar"][1]) > 1000
        assert np.array_equal(pts[:n], ref["lidar"][1]) and not pts[n:].any()
        assert obs["speed"][0] == ref["speed"][1]["speed"] == state.ego.speed
    assert env.input_data.keys() == ref.keys() and env.input_data["lidar"][0] == 4
    # rain streaks are seeded: a rig with another seed draws other pixels
    assert not np.array_equal(other_seed.render(state)["rgb_front"][1], obs["rgb_front"])


def test_state_entry_is_the_default_observation():
    plain, sensed = RouteEnv(), RouteEnv(sensors=small_rig())
    a, b = plain.reset(seed=3)[0], sensed.reset(seed=3)[0]
    assert _same(a, b[STATE_KEY])
    for _ in range(3):
        a = plain.step(np.array([0.5, 0.0, 0.0], np.float32))[0]
        b = sensed.step(np.array([0.5, 0.0, 0.0], np.float32))[0]
    assert _same(a, b[STATE_KEY])
    assert set(a) == {"speed", "route", "command", "progress"}


@pytest.mark.parametrize("bad, match", [
    ({"type": "sensor.camera.thermal", "id": "x"}, "unknown type"),
    ({**small_rig()[1], "id": "wide", "width": 5000}, "'width' must be an integer"),
    ({**small_rig()[1], "id": "far", "x": 4.0}, "more than CARLA's 3.0 m limit"),
    ({**small_rig()[1], "id": STATE_KEY}, "reserved"),
])
def test_invalid_declaration_raises_at_construction(bad, match):
    with pytest.raises(SensorSpecError, match=match):
        RouteEnv(sensors=small_rig([bad]))
    register_envs()
    with pytest.raises(SensorSpecError, match=match):
        gym.make(ROUTE_ENV_ID, sensors=[bad])


def test_two_resets_with_the_same_seed_give_identical_observations():
    env = RouteEnv(sensors=small_rig())
    first, _ = env.reset(seed=11)
    for _ in range(5):
        env.step(np.array([0.6, -0.1, 0.0], np.float32))
    again, _ = env.reset(seed=11)
    fresh, _ = RouteEnv(sensors=small_rig()).reset(seed=11)
    assert _same(first, again) and _same(first, fresh)
    assert first["lidar"]["count"] > 1000 and first["rgb_front"].any()
