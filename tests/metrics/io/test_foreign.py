"""Reading hand-written CARLA LB1 and LB2 checkpoints and re-scoring them."""

import json

import pytest

from metrics.io.foreign import read_checkpoint, rescore_record, stored_record
from metrics.io.leaderboard_json import LeaderboardFormatError

EMPTY_LB1 = {k: [] for k in (
    "collisions_layout", "collisions_pedestrian", "collisions_vehicle", "outside_route_lanes",
    "red_light", "route_dev", "route_timeout", "stop_infraction", "vehicle_blocked")}

LB1_FILE = {
    "_checkpoint": {
        "global_record": {
            "index": -1, "route_id": -1, "status": "Failed",
            "infractions": {"collisions_vehicle": 1.5},
            "scores": {"score_composed": 39.384, "score_penalty": 0.72715, "score_route": 80.0},
        },
        "progress": [3, 3],
        "records": [
            {"index": 0, "route_id": "RouteScenario_0", "status": "Completed",
             "infractions": {**EMPTY_LB1,
                 "collisions_vehicle": [
                     "Agent collided against object with type=vehicle.tesla.model3 and id=201 "
                     "at (x=191.44, y=-68.778, z=0.035)",
                     "Agent collided against object with type=vehicle.audi.tt and id=202 "
                     "at (x=10.0, y=20.0, z=0.0)"],
                 "red_light": ["Agent ran a red light 203 at (x=341.25, y=209.1, z=0.104)"],
                 "stop_infraction": ["Agent ran a stop with id=7 at (x=1.0, y=2.0, z=0.0)"],
                 "outside_route_lanes": ["Agent went outside its route lanes for about 123.4 "
                                         "meters (10.0% of the completed route)"]},
             "scores": {"score_composed": 18.144, "score_penalty": 0.18144, "score_route": 100.0},
             "meta": {"duration_game": 300.0, "duration_system": 900.0, "route_length": 1234.0}},
            {"index": 1, "route_id": "RouteScenario_0", "status": "Failed - Agent got blocked",
             "infractions": {**EMPTY_LB1,
                 "vehicle_blocked": ["Agent got blocked at (x=1.0, y=2.0, z=0.0)"]},
             "scores": {"score_composed": 40.0, "score_penalty": 1.0, "score_route": 40.0},
             "meta": {"duration_game": 200.0, "duration_system": 700.0, "route_length": 1234.0}},
            {"index": 2, "route_id": "RouteScenario_1", "status": "Completed",
             "infractions": dict(EMPTY_LB1),
             "scores": {"score_composed": 100.0, "score_penalty": 1.0, "score_route": 100.0},
             "meta": {"duration_game": 100.0, "duration_system": 300.0, "route_length": 766.0}},
        ],
    },
    "entry_status": "Finished with agent errors", "eligible": False, "sensors": [],
    "labels": [], "values": [],
}

LB2_FILE = {
    "_checkpoint": {
        "global_record": {"scores_mean": {"score_composed": 65.8, "score_penalty": 0.658,
                                          "score_route": 100.0}},
        "progress": [1, 2],
        "records": [
            {"index": 0, "route_id": "RouteScenario_3_rep0", "status": "Completed",
             "num_infractions": 2,
             "infractions": {
                 "min_speed_infractions": [
                     "Average speed is 80.0% of the surrounding traffic's one"],
                 "scenario_timeouts": ["Agent timed out a scenario"],
                 "collisions_vehicle": [], "yield_emergency_vehicle_infractions": []},
             "scores": {"score_composed": 65.8, "score_penalty": 0.658, "score_route": 100},
             "meta": {"route_length": 500.0, "duration_game": 60.0, "duration_system": 90.0}},
        ],
    },
    "entry_status": "Started",
}


@pytest.fixture
def lb1_path(tmp_path):
    p = tmp_path / "lb1.json"
    p.write_text(json.dumps(LB1_FILE))
    return p


def test_read_lb1_checkpoint(lb1_path):
    ck = read_checkpoint(lb1_path)
    assert ck.progress == (3, 3) and not ck.has_ib
    assert [(r.route_id, r.repetition) for r in ck.records] == [("0", 0), ("0", 1), ("1", 0)]
    assert dict(ck.stored_scores)["ds"] == 39.384
    assert ck.entry_status == "Finished with agent errors"
    rec = ck.records[0]
    assert dict(rec.infractions)["red_light"][0].startswith("Agent ran a red light 203")


def test_rescore_lb1_record_per_profile(lb1_path):
    rec = read_checkpoint(lb1_path).records[0]
    base = 0.6**2 * 0.7 * 0.9  # two vehicles, one red light, 10 % off-lane
    assert rescore_record(rec, "lb1").is_ == pytest.approx(base * 0.8)
    s = rescore_record(rec, "longest6")
    assert s.is_ == pytest.approx(base) and s.ds == pytest.approx(100 * base)
    assert s.count("collisions_vehicle") == 2 and s.offlane_m == 123.4
    assert ("red_light", 341.25, 209.1, 0.104) in s.locations
    assert rescore_record(rec, "lb1").status == "Completed"
    assert rescore_record(rec, "lb2").status == "Completed"  # has infractions: not Perfect


def test_rescore_keeps_failed_status_and_rc(lb1_path):
    rec = read_checkpoint(lb1_path).records[1]
    s = rescore_record(rec, "lb1")
    assert (s.status, s.rc, s.is_, s.ds) == ("Failed - Agent got blocked", 40.0, 1.0, 40.0)
    clean = read_checkpoint(lb1_path).records[2]
    assert rescore_record(clean, "lb2").status == "Perfect"


def test_read_and_rescore_lb2_checkpoint(tmp_path):
    p = tmp_path / "lb2.json"
    p.write_text(json.dumps(LB2_FILE))
    ck = read_checkpoint(p)
    rec = ck.records[0]
    assert (rec.route_id, rec.repetition, ck.progress) == ("3", 0, (1, 2))
    assert dict(ck.stored_scores)["is"] == 0.658
    # LB2.0: min speed 80 % -> 1 - 0.3 * 0.2 = 0.94; scenario timeout 0.7
    assert rescore_record(rec, "lb2").is_ == pytest.approx(0.94 * 0.7)
    # LB2.1: 1 / (1 + 0.4 * 0.2 + 0.4)
    assert rescore_record(rec, "lb21").is_ == pytest.approx(1 / 1.48)
    assert rescore_record(rec, "lb1").is_ == 1.0  # neither kind exists in LB1
    assert stored_record(rec, ()).is_ == 0.658


@pytest.mark.parametrize("payload", ["[1, 2]", '{"a": 1}', '{"_checkpoint": {"records": 3}}',
                                     "not json"])
def test_not_a_checkpoint(tmp_path, payload):
    p = tmp_path / "x.json"
    p.write_text(payload)
    with pytest.raises(LeaderboardFormatError, match="x.json"):
        read_checkpoint(p)


def test_unreadable_percentage_is_a_format_error(tmp_path):
    bad = json.loads(json.dumps(LB1_FILE))
    bad["_checkpoint"]["records"][0]["infractions"]["outside_route_lanes"] = ["off road"]
    p = tmp_path / "bad.json"
    p.write_text(json.dumps(bad))
    with pytest.raises(LeaderboardFormatError, match="off-lane percentage"):
        rescore_record(read_checkpoint(p).records[0], "lb1")
