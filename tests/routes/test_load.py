"""The suite loader: valid files load to RouteSpecs; each schema break is one clear line."""

from __future__ import annotations

import copy
import json

import pytest

from routes.load import SCENARIO_KINDS, SuiteError, load_suite_file, parse_suite
from routes.spec import RouteSpec, ScenarioSpec

GOOD = {
    "version": 1,
    "suite": "mini",
    "description": "two hand-written routes",
    "default_profile": "lb1",
    "routes": [
        {"route_id": "0", "town": "town03", "keypoints": [[0, 0], [100.5, 0]],
         "weather": "Clear", "daytime": "Noon", "traffic_density": 0.2,
         "pedestrian_density": 0.1, "seed": 7,
         "scenarios": [{"kind": "leading_brake", "trigger_s": 40, "params": {"decel": 6}}],
         "stats": {"length_m": 100.5, "intersections": 1}},
        {"route_id": "r1", "town": "town10", "keypoints": [[1, 2], [3, 4], [5, 6]],
         "weather": "HardRain", "daytime": "Night", "traffic_density": 1,
         "pedestrian_density": 0, "seed": 0, "profile": "longest6"},
    ],
}


def _bad(mutate) -> str:
    data = copy.deepcopy(GOOD)
    mutate(data)
    with pytest.raises(SuiteError) as info:
        parse_suite(data, "mini.json")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("mini.json: ")
    return message


def test_good_suite_builds_route_specs():
    suite = parse_suite(copy.deepcopy(GOOD), "mini.json")
    assert suite.name == "mini" and suite.default_profile == "lb1"
    assert suite.route_ids() == ("0", "r1")
    r0, r1 = suite.routes
    assert isinstance(r0, RouteSpec)
    assert r0.keypoints == ((0.0, 0.0), (100.5, 0.0))
    assert r0.scenarios == (ScenarioSpec("leading_brake", 40.0, {"decel": 6}),)
    assert r0.profile == "lb1"          # the suite default
    assert r1.profile == "longest6"     # its own
    assert r1.traffic_density == 1.0 and r1.scenarios == ()
    assert suite.stats["0"].length_m == 100.5 and suite.stats["0"].intersections == 1
    assert "r1" not in suite.stats


def test_subset_keeps_suite_order_and_rejects_unknown_ids():
    suite = parse_suite(copy.deepcopy(GOOD), "mini.json")
    assert suite.subset(["r1", "0"]).route_ids() == ("0", "r1")
    with pytest.raises(SuiteError, match="unknown route id.*9.*valid ids: 0, r1"):
        suite.subset(["9"])


@pytest.mark.parametrize("mutate, expected", [
    (lambda d: d["routes"][1].update(weather="Sunny"),
     "route 'r1': field 'weather': 'Sunny' is not one of Clear, Cloudy"),
    (lambda d: d["routes"][0].update(town="town11"), "route '0': field 'town'"),
    (lambda d: d["routes"][0].update(traffic_density=1.5),
     "route '0': field 'traffic_density': 1.5 is outside [0.0, 1.0]"),
    (lambda d: d["routes"][0].update(keypoints=[[0, 0]]), "field 'keypoints': must be a list"),
    (lambda d: d["routes"][0].update(keypoints=[[0, 0], [1, "a"]]), "field 'keypoints[1]'"),
    (lambda d: d["routes"][0].update(keypoints=[[0, 0], [1, float("nan")]]), "not finite"),
    (lambda d: d["routes"][0].pop("seed"), "route '0': field 'seed': is missing"),
    (lambda d: d["routes"][0].update(seed=-1), "field 'seed'"),
    (lambda d: d["routes"][0].update(seed=True), "field 'seed'"),
    (lambda d: d["routes"][0].update(colour="red"), "unknown key(s) colour"),
    (lambda d: d["routes"][1].update(route_id="0"), "route '0': field 'route_id': is duplicated"),
    (lambda d: d["routes"][0].update(route_id=3), "route '#0': field 'route_id'"),
    (lambda d: d["routes"][0]["scenarios"][0].update(kind="meteor"),
     "field 'scenarios[0].kind': 'meteor' is not one of leading_brake"),
    (lambda d: d["routes"][0]["scenarios"][0].pop("trigger_s"),
     "field 'scenarios[0].trigger_s': is missing"),
    (lambda d: d["routes"][0]["scenarios"][0]["params"].update(decel=[1]),
     "field 'scenarios[0].params.decel'"),
    (lambda d: d["routes"][0].update(profile="lb9"), "field 'profile': 'lb9' is not one of lb1"),
    (lambda d: d.update(default_profile="x"), "field 'default_profile'"),
    (lambda d: d.update(version=2), "field 'version': 2 is not supported"),
    (lambda d: d.update(routes=[]), "field 'routes': must be a non-empty list"),
    (lambda d: d.pop("suite"), "field 'suite': is missing"),
    (lambda d: d["routes"][0]["stats"].update(intersections=1.5), "stats.intersections"),
])
def test_each_schema_break_names_file_route_and_field(mutate, expected):
    assert expected in _bad(mutate)


def test_file_errors_are_one_line(tmp_path):
    missing = tmp_path / "none.json"
    with pytest.raises(SuiteError, match="none.json: cannot read route file"):
        load_suite_file(missing)
    broken = tmp_path / "broken.json"
    broken.write_text('{"version": 1,\n "suite": }')
    with pytest.raises(SuiteError, match=r"broken.json: not valid JSON \(line 2"):
        load_suite_file(broken)
    good = tmp_path / "good.json"
    good.write_text(json.dumps(GOOD))
    assert load_suite_file(good).source == str(good)


def test_scenario_kinds_cover_the_issue_list():
    assert len(SCENARIO_KINDS) >= 6 and len(set(SCENARIO_KINDS)) == len(SCENARIO_KINDS)
