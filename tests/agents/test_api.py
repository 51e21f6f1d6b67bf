"""The agent API: CARLA's shape, the leaderboard's plan downsampling, prediction checks."""

from __future__ import annotations

import numpy as np
import pytest

from agents.api import (
    AutonomousAgent,
    Location,
    Rotation,
    Track,
    Transform,
    VehicleControl,
    downsample_route,
    validate_predictions,
)
from harness.world.control import VehicleControl as WorldControl
from harness.world.layout import RoadOption

F, L, R = RoadOption.LANEFOLLOW, RoadOption.LEFT, RoadOption.CHANGELANERIGHT


def _route(options: list[RoadOption]) -> list[tuple[Transform, RoadOption]]:
    """A straight route along +x, 1 m per point."""
    return [(Transform(Location(float(i), 0.0), Rotation()), o) for i, o in enumerate(options)]


class Minimal(AutonomousAgent):
    def run_step(self, input_data, timestamp):
        return VehicleControl(throttle=0.5)


def test_vehicle_control_is_the_world_record():
    assert VehicleControl is WorldControl


def test_run_step_is_required():
    class NoStep(AutonomousAgent):
        pass

    with pytest.raises(TypeError):
        NoStep()


def test_defaults_follow_carla():
    agent = Minimal()
    assert agent.track is Track.SENSORS
    assert agent.sensors() == []
    assert agent.setup(None) is None and agent.destroy() is None
    assert agent.predictions is None
    assert agent.run_step({}, 0.0) == VehicleControl(throttle=0.5)


def test_downsample_keeps_command_changes_every_50_m_and_the_end():
    # 0..119 follow, 120..129 left, 130..139 follow: kept are the first point, every
    # point once more than 50 m were travelled since the last kept one, the command
    # changes and the end (hand-worked from the leaderboard rule).
    options = [F] * 120 + [L] * 10 + [F] * 10
    ids = downsample_route(_route(options), 50)
    assert ids == [0, 52, 104, 120, 130, 139]


def test_downsample_keeps_every_lane_change_point():
    options = [F] * 5 + [R] * 3 + [F] * 5
    ids = downsample_route(_route(options), 50)
    # the first point after the lane change is not a "change" (prev was a lane change)
    assert ids == [0, 5, 6, 7, 12]


def test_set_global_plan_stores_the_downsampled_plan():
    agent = Minimal()
    world = _route([F] * 120 + [L] * 10 + [F] * 10)
    gps = [({"lat": 0.0, "lon": i * 1e-5, "z": 0.0}, o) for i, (_, o) in enumerate(world)]
    agent.set_global_plan(gps, world)
    kept = [p.location.x for p, _ in agent._global_plan_world_coord]
    assert kept == [0.0, 52.0, 104.0, 120.0, 130.0, 139.0]
    assert [g["lon"] for g, _ in agent._global_plan] == pytest.approx(
        [x * 1e-5 for x in kept])


def test_validate_predictions_accepts_times_and_positions():
    out = validate_predictions({7: ([1.0, 1.5], [[0, 0], [1, 2]]), np.int64(3): ((2.0,), [[5, 5]])})
    assert set(out) == {7, 3}
    t, xy = out[7]
    assert t.shape == (2,) and xy.shape == (2, 2) and xy[1, 1] == 2.0


@pytest.mark.parametrize("bad, match", [
    ([1, 2], "must be a dict"),
    ({"a": ([1.0], [[0, 0]])}, "not an integer actor id"),
    ({1: ([1.0, 2.0], [[0, 0]])}, "must be"),
    ({1: ([1.0], [[np.nan, 0]])}, "NaN"),
    ({1: ([2.0, 1.0], [[0, 0], [1, 1]])}, "increase"),
    ({1: [1.0]}, "pair"),
])
def test_validate_predictions_rejects_bad_shapes(bad, match):
    with pytest.raises(ValueError, match=match):
        validate_predictions(bad)


def test_the_30_line_agent_of_docs_agents_md_drives_the_smoke_routes(tmp_path):
    """The code block of docs/agents.md, run as a user would (path:Class)."""
    from pathlib import Path

    from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode
    from metrics.records import RouteStatus
    from routes import load_suite

    doc = (Path(__file__).resolve().parents[2] / "docs" / "agents.md").read_text()
    code = doc.split("<!-- agent-example -->\n```python\n", 1)[1].split("```", 1)[0]
    assert len(code.strip().splitlines()) <= 40
    path = tmp_path / "follow_route.py"
    path.write_text(code)
    suite = load_suite("smoke")
    config = EpisodeConfig(agent=f"{path}:FollowRoute", profile="lb1")
    for i in (0, 1):  # straight through a light; a turn at a stop sign
        r = run_episode(EpisodeTask(i, 0, suite.routes[i]), config)
        assert r.status is RouteStatus.COMPLETED, r.extras.get("failure")
        assert r.route_completion == pytest.approx(100.0)
