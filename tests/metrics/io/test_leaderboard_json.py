"""results.json: the LB1 schema, lossless round trip through ``_ib``, atomic writes."""

import json
import math
import os

import pytest

from metrics.io.leaderboard_json import (
    LeaderboardFormatError,
    RunMeta,
    checkpoint_dict,
    read_results,
    write_checkpoint,
)
from metrics.records import ActorKind, EventKind, RouteStatus

META = RunMeta("expert", "longest6-like", "longest6", repetitions=2, total_routes=4)


@pytest.fixture
def results(route, ev, lb1_case):
    blocked = route("7", 1, RouteStatus.AGENT_BLOCKED, rc=42.5,
                    events=[ev(EventKind.VEHICLE_BLOCKED, 200.0, (5.0, 6.0, 0.0))],
                    extras={"scenario_count": 2, "x": float("nan"), "arr": [1, 2]})
    return [lb1_case, blocked]


def test_lb1_schema(results):
    d = checkpoint_dict(results, META)
    assert set(d) == {"_checkpoint", "entry_status", "eligible", "sensors", "labels", "values",
                      "_ib"}
    ck = d["_checkpoint"]
    assert ck["progress"] == [2, 4]
    rec = ck["records"][1]
    assert set(rec) == {"index", "route_id", "status", "infractions", "scores", "meta"}
    assert rec["route_id"] == "RouteScenario_7_rep1" and rec["index"] == 1
    assert rec["status"] == "Failed - Agent got blocked"
    assert set(rec["scores"]) == {"score_route", "score_penalty", "score_composed"}
    assert set(rec["meta"]) == {"route_length", "duration_game", "duration_system"}
    assert len(rec["infractions"]) == 9
    assert rec["infractions"]["vehicle_blocked"] == ["Agent got blocked at (x=5.0, y=6.0, z=0.0)"]
    g = ck["global_record"]
    assert (g["index"], g["route_id"], g["status"]) == (-1, -1, "Failed")
    # (22.68 + 42.5 + 0 + 0) / 4
    assert g["scores"]["score_composed"] == pytest.approx((22.68 + 42.5) / 4)
    assert g["meta"]["exceptions"] == [["RouteScenario_7_rep1", 1, "Failed - Agent got blocked"]]
    assert len(d["labels"]) == 12 and len(d["values"]) == 12
    assert d["values"][0] == f"{(22.68 + 42.5) / 4:.3f}"
    assert d["entry_status"] == "Started" and d["eligible"] is False


def test_lb2_profile_adds_num_infractions(results):
    d = checkpoint_dict(results, RunMeta("a", "s", "lb2", 1, 2))
    rec = d["_checkpoint"]["records"][0]
    assert rec["num_infractions"] == 4 and len(rec["infractions"]) == 12
    assert len(d["labels"]) == 15 and d["entry_status"] == "Finished"


def test_finished_with_agent_errors_quirk(results):
    d = checkpoint_dict(results, RunMeta("a", "s", "lb1", 1, 2))
    assert d["entry_status"] == "Finished with agent errors"


def test_round_trip_is_lossless(tmp_path, results, route, ev):
    exact = route("9", events=[ev(EventKind.COLLISION_PEDESTRIAN, 0.1 + 0.2, (1 / 3, 2.0, 0.0),
                                  5, ActorKind.PEDESTRIAN),
                               ev(EventKind.OUTSIDE_ROUTE_LANES, 9.0, value=math.pi)])
    items = [results[0], exact]
    path = tmp_path / "results.json"
    write_checkpoint(path, items, META)
    back, meta = read_results(path)
    assert back == items and meta == META
    text = path.read_text()
    assert "NaN" not in text and json.loads(text)["_checkpoint"]["records"][1]["index"] == 1
    assert list(json.loads(text)) == sorted(json.loads(text))  # sort_keys like CARLA


def test_nan_extras_become_null(tmp_path, results):
    path = tmp_path / "results.json"
    write_checkpoint(path, results, META)
    back, _ = read_results(path)
    assert back[1].extras == {"scenario_count": 2, "x": None, "arr": [1, 2]}


def test_atomic_write_leaves_old_file_on_failure(tmp_path, results, route, ev, monkeypatch):
    path = tmp_path / "results.json"
    write_checkpoint(path, results, META)
    before = path.read_text()
    bad = route(events=[ev(EventKind.OUTSIDE_ROUTE_LANES)])  # no percentage: cannot score
    with pytest.raises(ValueError):
        write_checkpoint(path, [bad], META)
    assert path.read_text() == before
    assert os.listdir(tmp_path) == ["results.json"]  # no temp file left


def test_read_results_rejects_carla_files(tmp_path):
    p = tmp_path / "carla.json"
    p.write_text(json.dumps({"_checkpoint": {"records": []}}))
    with pytest.raises(LeaderboardFormatError, match="--rescore"):
        read_results(p)
