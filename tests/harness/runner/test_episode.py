"""One route record over the real world: every fault of an agent becomes a record."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode
from metrics.records import RouteStatus
from routes import load_suite

AGENTS = Path(__file__).with_name("fault_agents.py")


@pytest.fixture(scope="module")
def straight_route():
    """Smoke route 0: 150 m straight through a signalised junction, town01."""
    return load_suite("smoke").routes[0]


def _run(route, agent: str, tmp_path, **kw):
    cfg = EpisodeConfig(agent=f"{AGENTS}:{agent}", profile="lb1", log_dir=str(tmp_path), **kw)
    return run_episode(EpisodeTask(0, 0, route), cfg)


def _log(tmp_path) -> str:
    return (tmp_path / "0_rep0.log").read_text()


def test_straight_agent_completes_the_straight_route(straight_route, tmp_path):
    r = _run(straight_route, "Straight", tmp_path)
    assert r.status is RouteStatus.COMPLETED
    assert r.route_completion == pytest.approx(100.0)
    assert r.route_length_m == pytest.approx(150.0, abs=0.5)  # lb1: keypoint polyline
    assert 5.0 < r.duration_game_s < 60.0
    summary = r.extras["summary"]
    assert summary["mean_speed_mps"] > 3.0
    assert r.extras["wall_agent_step_s"]["calls"] == round(r.duration_game_s / 0.05)
    assert r.extras["kernels"]["numpy"] == np.__version__  # what drove the floats
    assert not (tmp_path / "0_rep0.log").exists(), "no log for a clean record"


def _strip_wall(r):
    """The record without its wall times (the only fields a determinism check may differ in)."""
    return r.reproducible_part()


def test_same_seed_same_record(straight_route, tmp_path):
    a = _run(straight_route, "Straight", tmp_path / "a")
    b = _run(straight_route, "Straight", tmp_path / "b")
    assert _strip_wall(a) == _strip_wall(b)


def test_same_seed_same_record_for_the_shipped_sensor_agent(straight_route):
    """The shipped InteractionNet (torch, cameras, LiDAR) drives the same record twice in one
    process: the second run, after the first has warmed every cache, changes nothing, down to
    the published predictions' ADE samples."""
    cfg = EpisodeConfig(agent="interactionnet", profile="lb1", max_game_s=7.0)
    a = run_episode(EpisodeTask(0, 0, straight_route), cfg)
    b = run_episode(EpisodeTask(0, 0, straight_route), cfg)
    assert a.duration_game_s == pytest.approx(7.0, abs=0.1)
    assert a.extras["summary"]["n_predictions"] > 0  # predictions scored against 5 s of truth
    assert a.extras["summary"]["mean_speed_mps"] > 0.1  # it moved
    assert a.extras["kernels"]["torch"] == torch.__version__
    assert _strip_wall(a) == _strip_wall(b)


@pytest.mark.parametrize("agent, status, message", [
    ("RaiseInSetup", RouteStatus.AGENT_SETUP_FAILED, "RuntimeError: cannot load weights"),
    ("BadSensors", RouteStatus.AGENT_SETUP_FAILED, "unknown type 'sensor.camera.xray'"),
    ("RaiseInRunStep", RouteStatus.AGENT_CRASHED, "ValueError: planner exploded"),
    ("NaNControl", RouteStatus.AGENT_CRASHED, "steer=nan is not finite"),
    ("OutOfRange", RouteStatus.AGENT_CRASHED, "throttle=1.5 is outside [0.0, 1.0]"),
    ("NotAControl", RouteStatus.AGENT_CRASHED, "must be a VehicleControl, got tuple"),
    ("NoSuchAgent", RouteStatus.AGENT_SETUP_FAILED, "has no class 'NoSuchAgent'"),
])
def test_agent_faults_become_records(straight_route, tmp_path, agent, status, message):
    r = _run(straight_route, agent, tmp_path)
    assert r.status is status
    assert message in r.extras["failure"]
    assert message in _log(tmp_path)
    if agent == "RaiseInRunStep":
        assert "Traceback" in _log(tmp_path) and "fault_agents.py" in _log(tmp_path)
        assert r.duration_game_s == pytest.approx(1.0)


def test_hanging_run_step_times_out(straight_route, tmp_path):
    start = time.monotonic()
    r = _run(straight_route, "HangInRunStep", tmp_path, step_timeout_s=0.5)
    assert time.monotonic() - start < 20.0
    assert r.status is RouteStatus.AGENT_TIMED_OUT
    assert "exceeded 0.5 s" in r.extras["failure"]
    assert r.duration_game_s == pytest.approx(0.5)


def test_sensor_agent_gets_its_sensors_and_the_plan(straight_route, tmp_path):
    r = _run(straight_route, "SpeedReader", tmp_path)
    assert r.status is RouteStatus.COMPLETED, r.extras.get("failure")


def test_record_writes_a_video_of_the_record(straight_route, tmp_path):
    import cv2

    r = _run(straight_route, "RaiseInRunStep", tmp_path, video_dir=str(tmp_path / "videos"))
    assert r.status is RouteStatus.AGENT_CRASHED  # after 1 s: 20 ticks, 20 frames
    videos = list((tmp_path / "videos").iterdir())
    assert [v.name for v in videos] == ["0_rep0.mp4"]
    cap = cv2.VideoCapture(str(videos[0]))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 20
    cap.release()


def test_published_predictions_are_scored_in_closed_loop(straight_route, tmp_path):
    r = _run(straight_route, "ConstantVelocityPredictor", tmp_path)
    s = r.extras["summary"]
    assert s["n_predictions"] > 100
    # constant velocity over 0.5-2 s: small errors, growing with the horizon
    assert 0.0 < s["ade_m"] < s["fde_m"] < 5.0


@pytest.mark.parametrize("agent", ["expert", "rule-based"])
def test_privileged_agents_know_the_town_and_pass_a_lane_obstacle(straight_route, agent,
                                                                  monkeypatch):
    """The runner's privileged view names the town, so the agents read the map (MAP track):
    they pull out onto the opposite lane around the broken-down car and finish the route.
    Without the map they waited behind it until the route timed out."""
    from harness.world.world import World
    from routes.spec import ScenarioSpec

    route = dataclasses.replace(straight_route, traffic_density=0.0, pedestrian_density=0.0,
                                scenarios=(ScenarioSpec("lane_obstacle", 60.0, {}),))
    seen: list[tuple[int, float]] = []  # (static obstacles, ego y) per tick
    step = World.step

    def logged(self, control):
        out = step(self, control)
        seen.append((len(self.statics), self.ego.y))
        return out

    monkeypatch.setattr(World, "step", logged)
    r = run_episode(EpisodeTask(0, 0, route), EpisodeConfig(agent=agent, profile="lb1"))
    assert r.status is RouteStatus.COMPLETED
    # the pass itself drives on an opposite lane: CARLA's OutsideRouteLanesTest counts it
    assert {e.kind.value for e in r.events} == {"outside_route_lanes"}
    assert any(n for n, _ in seen)  # the obstacle was placed ...
    lateral = max(abs(y - 388.25) for _, y in seen)  # the route runs along y = 388.25
    assert 3.0 < lateral < 4.5  # ... and passed on the opposite lane, one lane over
