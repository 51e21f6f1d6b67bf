"""Extra metrics: savgol, Bench2Drive comfort, mean speed / stopped time, closed-loop ADE/FDE."""

import math

import numpy as np
import pytest

from metrics.extras import (
    ComfortConfig,
    aggregate_extras,
    comfort_score,
    compact_extras,
    extras_values,
    prediction_errors,
    savgol,
    score_predictions,
)


def test_savgol_exact_on_quadratics_and_derivative():
    t = np.arange(30) * 0.1
    x = 3.0 * t**2 - t + 2.0
    assert np.allclose(savgol(x, 7, 2), x)
    assert np.allclose(savgol(x, 7, 2, deriv=1, delta=0.1), 6.0 * t - 1.0)
    both = savgol(np.stack([x, 2 * x]), 7, 2)
    assert np.allclose(both[1], 2 * x)
    with pytest.raises(ValueError):
        savgol(x[:5], 7, 2)


def _samples(n, dt=0.1, ax=None, yaw_rate=None, speed=5.0):
    t = np.arange(n) * dt
    return {
        "t": t.tolist(),
        "speed": np.full(n, speed).tolist(),
        "yaw": np.zeros(n).tolist(),
        "ax": (np.zeros(n) if ax is None else ax).tolist(),
        "ay": np.zeros(n).tolist(),
        "yaw_rate": (np.zeros(n) if yaw_rate is None else yaw_rate).tolist(),
    }


def test_comfort_straight_cruise_is_fully_comfortable():
    assert comfort_score(_samples(60)) == 1.0


def test_comfort_one_hard_brake_chunk_of_three():
    ax = np.zeros(60)
    ax[25:35] = -6.0  # below -4.05 m/s^2, inside the second 20-sample chunk
    assert comfort_score(_samples(60, ax=ax)) == pytest.approx(2 / 3)  # 2 of 3 chunks ok
    # a trailing partial chunk is dropped: 65 samples are still 3 chunks
    ax2 = np.zeros(65)
    ax2[61:] = -6.0
    assert comfort_score(_samples(65, ax=ax2)) == 1.0


def test_comfort_subsamples_20hz_to_b2d_rate():
    # 120 ticks at 20 Hz -> 60 samples at 0.1 s -> 3 chunks
    ax = np.zeros(120)
    ax[50:70] = -6.0
    assert comfort_score(_samples(120, dt=0.05, ax=ax)) == pytest.approx(2 / 3)


def test_comfort_yaw_rate_bound_and_degree_option():
    rate = np.full(40, 0.5)  # rad/s: inside 0.95 ...
    assert comfort_score(_samples(40, yaw_rate=rate)) == 1.0
    # ... but 28.6 deg/s if read as CARLA's degrees
    assert comfort_score(_samples(40, yaw_rate=rate), ComfortConfig(yaw_rate_in_degrees=True)) == 0
    assert math.isnan(comfort_score(_samples(5)))


def test_mean_speed_and_time_stopped():
    s = _samples(100, dt=0.05)
    s["speed"] = [0.0] * 40 + [10.0] * 60
    v = extras_values({"ego_samples": s})
    assert v["mean_speed_mps"] == pytest.approx(6.0)
    assert v["time_stopped_s"] == pytest.approx(2.0)  # 40 ticks x 0.05 s


def test_prediction_errors_analytic():
    track_t = np.arange(0, 5.01, 0.05)
    track_xy = np.stack([track_t, np.zeros_like(track_t)], axis=1)  # 1 m/s along +x
    pt = np.array([1.0, 2.0, 3.0])
    lateral = np.stack([pt, np.ones(3)], axis=1)  # 1 m to the side at every step
    assert prediction_errors(pt, lateral, track_t, track_xy) == pytest.approx((1.0, 1.0))
    drift = np.stack([pt, np.array([0.0, 1.0, 2.0])], axis=1)
    assert prediction_errors(pt, drift, track_t, track_xy) == pytest.approx((1.0, 2.0))
    late = np.stack([pt + 3, np.zeros(3)], axis=1)
    assert prediction_errors(pt + 3, late, track_t, track_xy) is None  # beyond the track
    out = score_predictions(
        [(7, pt, lateral), (7, pt + 3, late), (8, pt, lateral)], {7: (track_t, track_xy)}
    )
    assert out == {"ade": [1.0], "fde": [1.0], "n_incomplete": 2}


def test_compact_extras_keeps_values():
    raw = {"ego_samples": _samples(60), "prediction": {"ade": [1.0, 3.0], "fde": [2.0, 4.0],
                                                        "n_incomplete": 1},
           "scenario_count": 4, "failure": "x"}
    compact = compact_extras(raw)
    assert "ego_samples" not in compact and compact["failure"] == "x"
    assert extras_values(compact) == extras_values(raw)
    assert extras_values(compact)["ade_m"] == 2.0
    assert compact["summary"]["n_incomplete"] == 1.0


def test_aggregate_extras_pools_predictions():
    a = {"mean_speed_mps": 4.0, "ade_m": 1.0, "fde_m": 2.0, "n_predictions": 1.0,
         "scenario_count": 2.0}
    b = {"mean_speed_mps": 6.0, "ade_m": 4.0, "fde_m": 5.0, "n_predictions": 3.0,
         "scenario_count": 1.0}
    c = {"mean_speed_mps": math.nan}
    out = aggregate_extras([a, b, c])
    assert out["mean_speed_mps"] == 5.0
    assert out["ade_m"] == pytest.approx((1 + 12) / 4) and out["n_predictions"] == 4.0
    assert out["scenario_count"] == 3.0 and math.isnan(out["comfort_pct"])
