"""The shipped suites: they validate, and their statistics match the [runner] table."""

from __future__ import annotations

import collections
import statistics

import numpy as np
import pytest

from harness.world.towns import get_town
from routes import list_suites, load_suite
from routes.load import SCENARIO_KINDS
from routes.spec import ALL_WEATHERS, DAYTIMES, WEATHERS
from routes.walk import Route, crossings


def _stats(suite):
    return [suite.stats[r.route_id] for r in suite.routes]


def test_every_shipped_suite_validates():
    names = list_suites()
    assert {"longest6-like", "town05-short-like", "town05-long-like", "smoke",
            "training"} <= set(names)
    for name in names:
        suite = load_suite(name)
        assert suite.name == name
        assert len(suite.stats) == len(suite.routes), "the generator records every route's stats"


def test_longest6_like():
    s = load_suite("longest6-like")
    assert len(s.routes) == 36 and s.default_profile == "longest6"
    towns = [r.town for r in s.routes]
    assert towns == [f"town0{t}" for t in range(1, 7) for _ in range(6)]  # blocks of 6
    pairs = [(r.weather, r.daytime) for r in s.routes]
    assert len(set(pairs)) == 36
    assert set(collections.Counter(w for w, _ in pairs).values()) == {6}
    assert set(collections.Counter(d for _, d in pairs).values()) == {6}
    assert {w for w, _ in pairs} == set(WEATHERS) and {d for _, d in pairs} == set(DAYTIMES)
    lengths = [st.length_m for st in _stats(s)]
    assert 700.0 <= min(lengths) and max(lengths) <= 2800.0
    assert 1400.0 <= statistics.mean(lengths) <= 1600.0
    assert all(r.traffic_density == 1.0 for r in s.routes)
    assert all(r.scenarios for r in s.routes)
    assert {sc.kind for r in s.routes for sc in r.scenarios} == set(SCENARIO_KINDS)


@pytest.mark.parametrize("name, lo, hi, junctions", [
    ("town05-short-like", 100.0, 500.0, (2.5, 3.5)),
    ("town05-long-like", 1000.0, 2000.0, (8.0, 12.0)),
])
def test_town05_suites(name, lo, hi, junctions):
    s = load_suite(name)
    assert len(s.routes) == 10 and s.default_profile == "lb1"
    assert {r.town for r in s.routes} == {"town05"}
    assert {(r.weather, r.daytime) for r in s.routes} == {("Clear", "Noon")}
    assert all(r.traffic_density == 1.0 for r in s.routes)
    stats = _stats(s)
    assert all(lo <= st.length_m <= hi for st in stats)
    assert junctions[0] <= statistics.mean(st.intersections for st in stats) <= junctions[1]
    per_km = [len(r.scenarios) / (st.length_m / 1000.0) for r, st in zip(s.routes, stats)]
    assert min(per_km) >= 4.0, "dense adversarial events"
    # the stored statistics are what the town's planner gives for the keypoints
    town = get_town("town05")
    for r, st in zip(s.routes, stats):
        dense = town.plan_route(np.asarray(r.keypoints))
        assert dense.length_m == pytest.approx(st.length_m, abs=0.01)
        route = Route(None, r.keypoints, dense, crossings(town, dense))
        assert route.intersections == st.intersections


def test_smoke():
    s = load_suite("smoke")
    assert len(s.routes) == 3
    assert all(st.length_m <= 200.0 for st in _stats(s))
    assert all(r.traffic_density <= 0.2 for r in s.routes)


def test_training():
    s = load_suite("training")
    assert len(s.routes) >= 100
    towns = {r.town for r in s.routes}
    assert "town05" not in towns and len(towns) >= 8
    assert {r.weather for r in s.routes} == set(ALL_WEATHERS)
    assert {r.daytime for r in s.routes} == set(DAYTIMES)
    assert len({(r.weather, r.daytime) for r in s.routes}) == len(ALL_WEATHERS) * len(DAYTIMES)
    traffic = [r.traffic_density for r in s.routes]
    assert min(traffic) <= 0.3 and max(traffic) >= 0.9
    counts = {len(r.scenarios) for r in s.routes}
    assert min(counts) == 0 and max(counts) >= 2
    lengths = [st.length_m for st in _stats(s)]
    assert max(lengths) > 3 * min(lengths), "varied lengths"
