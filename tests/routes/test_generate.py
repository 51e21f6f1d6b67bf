"""The generator: deterministic, drivable, and what each recipe asks for."""

from __future__ import annotations

import json

import numpy as np
import pytest

from harness.world.towns import get_town
from routes import SUITES_DIR
from routes.generate import build, main, recipe, render, with_town05
from routes.load import parse_suite
from routes.scenes import MIN_GAP_M, candidates
from routes.walk import passes_crosswalk, random_walk, realise


@pytest.mark.parametrize("name", ["smoke", "town05-short-like", "town05-long-like"])
def test_suite_file_is_reproduced_byte_for_byte(name):
    text = render(build(recipe(name)))
    assert text == (SUITES_DIR / f"{name}.json").read_text(encoding="utf-8")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["longest6-like", "training"])
def test_big_suite_file_is_reproduced_byte_for_byte(name):
    text = render(build(recipe(name)))
    assert text == (SUITES_DIR / f"{name}.json").read_text(encoding="utf-8")


def test_generator_check_mode(tmp_path, capsys):
    assert main(["--suite", "smoke", "--out", str(tmp_path)]) == 0
    assert main(["--suite", "smoke", "--out", str(tmp_path), "--check"]) == 0
    (tmp_path / "smoke.json").write_text("{}")
    assert main(["--suite", "smoke", "--out", str(tmp_path), "--check"]) == 1
    assert "DIFFERS" in capsys.readouterr().out


def test_with_town05_adds_town05_to_training():
    r = with_town05(recipe("training"))
    assert r.name == "training-with-town05" and "town05" in r.towns
    assert set(r.towns) - {"town05"} == set(recipe("training").towns)


def realise_suite_route(town, spec):
    """The suite route as a routes.walk.Route (its dense plan and crossings)."""
    from routes.walk import Route, crossings

    dense = town.plan_route(np.asarray(spec.keypoints))
    return Route(None, spec.keypoints, dense, crossings(town, dense))


def test_smoke_routes_pass_light_stop_and_crosswalk():
    town = get_town("town01")
    suite = parse_suite(json.loads((SUITES_DIR / "smoke.json").read_text()), "smoke.json")
    assert len(suite.routes) == 3
    controls = []
    for r in suite.routes:
        assert suite.stats[r.route_id].length_m <= 200.0
        dense = town.plan_route(np.asarray(r.keypoints))
        assert dense.length_m <= 200.0
        lanes = []
        for lane in dense.lane_indices:
            if not lanes or lanes[-1] != lane:
                lanes.append(lane)
        controls.append({type(town.control_for_lane(a)).__name__
                         for a, b in zip(lanes, lanes[1:])
                         if town.junction_of_lane(b) is not None})
    assert "TrafficLight" in controls[0]
    assert "StopSign" in controls[1]
    assert [s.kind for s in suite.routes[2].scenarios] == ["pedestrian_in_turn"]
    route2 = realise_suite_route(town, suite.routes[2])
    assert passes_crosswalk(town, route2)
    assert all(r.traffic_density <= 0.2 for r in suite.routes)


def test_scenario_candidates_keep_their_distances():
    town = get_town("town01")
    rng = np.random.default_rng(3)
    route = None
    while route is None:
        walk = random_walk(town, rng, lambda length, n, since: length >= 900.0)
        route = realise(town, walk) if walk else None
    found = candidates(town, route)
    assert found and all(5.0 <= s <= route.length_m - 30.0 for _, s in found)
    for c in route.crossings:
        kinds = {k for k, s in found if abs(s - (c.s_in - 40.0)) < 0.11}
        assert kinds & {"red_light_runner", "unsignalised_crossing"}
    from routes.scenes import place_scenarios

    placed = place_scenarios(town, route, rng, 4)
    triggers = [p["trigger_s"] for p in placed]
    assert triggers == sorted(triggers)
    assert all(b - a >= MIN_GAP_M for a, b in zip(triggers, triggers[1:]))
