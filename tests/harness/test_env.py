"""gymnasium env ib/Route-v0: check_env, actions, termination vs truncation, route files,
registration without import side effects."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from harness.env import EnvConfig, RouteEnv, default_route
from harness.registration import ROUTE_ENV_ID, register_envs
from harness.world.config import EMPTY
from harness.world.control import InvalidControlError, VehicleControl


def test_passes_gymnasium_env_checker():
    env = RouteEnv()
    check_env(env, skip_render_check=True)


def test_registration_is_explicit_and_idempotent():
    code = "import harness, gymnasium; print('ib/Route-v0' in gymnasium.registry)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False" and out.stderr == ""
    register_envs()
    register_envs()
    env = gym.make(ROUTE_ENV_ID, config=EnvConfig(world=EMPTY))
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["route_completion"] == 0.0
    env.close()


def test_array_and_control_actions_agree_and_invalid_is_rejected():
    a, b = RouteEnv(), RouteEnv()
    a.reset(seed=4)
    b.reset(seed=4)
    for _ in range(30):
        oa, ra, *_ = a.step(np.array([0.6, 0.1, 0.0], np.float32))
        ob, rb, *_ = b.step(VehicleControl(throttle=float(np.float32(0.6)),
                                           steer=float(np.float32(0.1))))
    assert np.array_equal(oa["route"], ob["route"]) and ra == rb
    with pytest.raises(InvalidControlError):
        a.step(np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(InvalidControlError):
        a.step(np.array([0.5, 1.5, 0.0]))


def _follow(obs):
    """Pure pursuit on the observation's ego-frame route (y right)."""
    x, y = obs["route"][2]
    steer = float(np.clip(2.0 * math.atan2(y, max(x, 0.5)), -1.0, 1.0))
    slow = obs["speed"][0] > 6.0
    return VehicleControl(throttle=0.0 if slow else 0.5, steer=steer)


def test_terminated_at_route_end_truncated_at_time_limit():
    route = replace(default_route(length_m=60.0), traffic_density=0.0, pedestrian_density=0.0)
    env = RouteEnv(route, EnvConfig(world=EMPTY))
    obs, _ = env.reset(seed=0)
    total = 0.0
    for _ in range(2000):
        obs, r, term, trunc, info = env.step(_follow(obs))
        total += r
        if term or trunc:
            break
    assert term and not trunc
    assert info["route_completion"] > 95.0 and info["collisions"] == ()
    assert total == pytest.approx(info["route_index"])

    env = RouteEnv(route, EnvConfig(world=EMPTY, time_limit_s=1.0))
    env.reset(seed=0)
    flags = [env.step(VehicleControl(brake=1.0))[2:4] for _ in range(20)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])


def test_reset_from_a_route_file(tmp_path):
    r = default_route(length_m=80.0)
    doc = {"version": 1, "suite": "t", "default_profile": "lb1", "routes": [
        {"route_id": rid, "town": r.town, "keypoints": [list(p) for p in r.keypoints],
         "weather": "Clear", "daytime": "Noon", "traffic_density": 0.0,
         "pedestrian_density": 0.0, "seed": 3} for rid in ("a", "b")]}
    path = tmp_path / "t.json"
    path.write_text(json.dumps(doc))
    env = RouteEnv(config=EnvConfig(world=EMPTY))
    env.reset(seed=1, options={"route": str(path), "route_id": "b"})
    assert env.route_spec.route_id == "b"
    env.reset(seed=1, options={"route": r})
    assert env.route_spec is r


def test_info_carries_this_ticks_collision_and_criteria_events():
    from metrics.records import ActorKind, EventKind

    route = replace(default_route(length_m=80.0), traffic_density=0.0, pedestrian_density=0.0)
    env = RouteEnv(route, EnvConfig(world=EMPTY))
    env.reset(seed=0)
    w = env.world
    p = w.route.points[15]
    oid = w.spawn_static_obstacle(p[0], p[1], float(w.route.yaw[15]), 4.0, 2.0)
    seen_collisions, seen_events = [], []
    for _ in range(100):
        *_, info = env.step(VehicleControl(throttle=0.6))
        seen_collisions.extend(info["collisions"])
        seen_events.extend(info["events"])
    assert [(c.other_kind, c.other_id) for c in seen_collisions][:1] == [(ActorKind.LAYOUT, oid)]
    assert any(e.kind is EventKind.COLLISION_LAYOUT and e.other_id == oid for e in seen_events)
