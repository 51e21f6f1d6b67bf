"""Per-tick samples: ego rows in the metrics schema; prediction errors as metrics scores them."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from harness.runner.samples import Samples
from harness.world.state import ActorTable
from metrics.extras import score_predictions


def _state(t: float, actors: dict[int, tuple[float, float]], yaw: float = 0.0):
    ids = np.array(sorted(actors), np.int64)
    n = len(ids)
    z = np.zeros(n)
    table = ActorTable(ids, np.zeros(n, np.int8), np.array([actors[i][0] for i in ids]),
                       np.array([actors[i][1] for i in ids]), z, z, z, z, z, z, z, z)
    ego = SimpleNamespace(yaw=yaw, speed=5.0, acceleration=1.0, lateral_acceleration=2.0,
                          yaw_rate=0.1)
    return SimpleNamespace(t=t, ego=ego, actors=table)


def test_ego_rows_rotate_acceleration_into_the_world_frame():
    s = Samples()
    s.add_state(_state(0.05, {}, yaw=math.pi / 2))
    s.add_state(_state(0.05, {}))  # the same tick again is dropped
    e = s.extras()["ego_samples"]
    assert e["t"] == [0.05] and e["speed"] == [5.0]
    # heading +y: longitudinal 1 m/s^2 along +y, lateral (left) 2 m/s^2 along -x
    assert e["ax"] == [pytest.approx(-2.0)] and e["ay"] == [pytest.approx(1.0)]


def test_prediction_summary_equals_metrics_scoring():
    rng = np.random.default_rng(0)
    s = Samples()
    truth = {7: lambda t: (2.0 * t, 1.0), 9: lambda t: (0.0, -3.0 * t + t * t)}
    published = []
    for k in range(60):
        t = 0.05 * k
        st = _state(t, {a: f(t) for a, f in truth.items()} if k < 50 else {7: truth[7](t)})
        s.add_state(st)
        if k % 3 == 0:
            horizon = t + np.array([0.5, 1.0]) if k % 2 else t + np.array([0.25, 0.5, 0.75])
            preds = {a: (horizon, np.array([f(h) for h in horizon]) + rng.normal(0, 0.3, (len(
                horizon), 2))) for a, f in truth.items()}
            s.add_predictions(t, preds, st)
            published += [(a, p[0], p[1]) for a, p in preds.items()]
    tracks = {a: (np.array(tt), np.array(xy)) for a, (tt, xy) in s.tracks.items()}
    expected = score_predictions(published, tracks)
    got = s.prediction_summary()
    assert got["n_incomplete"] == expected["n_incomplete"] > 0  # horizons past the end
    assert got["ade"] == pytest.approx(expected["ade"], abs=2e-6)
    assert got["fde"] == pytest.approx(expected["fde"], abs=2e-6)
    assert len(got["ade"]) + got["n_incomplete"] == len(published)


def test_detection_keys_of_a_sensors_agent_are_matched_to_the_nearest_vehicle():
    s = Samples()
    st = _state(0.0, {7: (10.0, 0.0), 9: (30.0, 0.0)})
    s.add_state(st)
    horizon = np.array([0.5, 1.0])
    preds = {-1: (horizon, np.array([[11.0, 0.5], [12.0, 0.5]])),   # 1.1 m from vehicle 7
             -2: (horizon, np.array([[50.0, 0.0], [51.0, 0.0]]))}   # 20 m from anything
    s.add_predictions(0.0, preds, st)
    assert [p[0] for p in s.predictions] == [7]
    assert set(s.tracks) == {7}
    for k in range(1, 25):
        s.add_state(_state(0.05 * k, {7: (10.0 + 2.0 * 0.05 * k, 0.0), 9: (30.0, 0.0)}))
    got = s.prediction_summary()
    # vehicle 7 is at x = 11 and 12 at t = 0.5 and 1.0: the error is the 0.5 m lateral offset
    assert got["ade"] == [pytest.approx(0.5)] and got["fde"] == [pytest.approx(0.5)]
