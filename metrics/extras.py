"""Extra metrics CARLA lacks, reported next to (never inside) DS/RC/IS.

The runner stores raw per-route samples in ``RouteResult.extras`` (JSON-safe lists);
this module turns them into numbers. Schema of ``RouteResult.extras``:

``extras["ego_samples"]``: dict of equal-length lists, one entry per simulation tick:
    ``t``: simulation time, s (strictly increasing);
    ``speed``: ego speed, m/s;
    ``yaw``: ego heading, rad, CCW from +x (world frame);
    ``ax``, ``ay``: ego acceleration in the world frame, m/s^2;
    ``yaw_rate``: ego yaw rate, rad/s.
``extras["prediction"]``: dict with the runner's closed-loop prediction errors,
    ``ade``: list of per-prediction ADE, m; ``fde``: list of per-prediction FDE, m;
    ``n_incomplete``: predictions whose horizon ran past the actor's observed track
    (excluded). The runner computes each entry with :func:`prediction_errors`.
``extras["scenario_count"]``: scenario events placed on the route (int).
``extras["summary"]``: the compact form :func:`compact_extras` makes of the above: the
    :data:`EXTRA_COLUMNS` values (None for missing) plus ``n_incomplete``. The runner
    should store the compact form (raw samples make ``results.json`` megabytes per route);
    :func:`extras_values` reads either.

Missing keys give NaN values (an empty cell in the CSVs).

Comfort follows Bench2Drive's smoothness (metrics spec §5; Thinklab-SJTU/Bench2Drive@0.0.4
``tools/efficiency_smoothness_benchmark.py``): 20-sample chunks at 0.1 s, Savitzky-Golay
(window 7, order 2) smoothing, a chunk is comfortable iff every sample is strictly inside
all six bounds; route score = comfortable chunks / chunks. Two documented deviations
are switchable in :class:`ComfortConfig`: B2D's code compares the *smoothed yaw rate*
against the yaw-acceleration bound (``yaw_acc_is_yaw_rate=True`` reproduces it), and
CARLA's angular velocity is in deg/s while the bounds are labelled rad/s
(``yaw_rate_in_degrees=True`` reproduces the code's numbers).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from metrics.records import RouteResult

STOPPED_SPEED_MPS = 0.1
"""Below this speed the ego counts as stopped (the AgentBlocked threshold, spec §2.2)."""

EXTRA_COLUMNS = (
    "mean_speed_mps",
    "time_stopped_s",
    "comfort_pct",
    "ade_m",
    "fde_m",
    "n_predictions",
    "scenario_count",
)
"""Per-route extra metrics, in CSV column order."""


@dataclass(frozen=True)
class ComfortBounds:
    """Bench2Drive comfort bounds (metrics spec §5; ``efficiency_smoothness_benchmark.py``).

    Attributes:
        lon_acc_min, lon_acc_max: longitudinal acceleration range, m/s^2.
        lat_acc_abs: |lateral acceleration| bound, m/s^2.
        jerk_abs: |magnitude jerk| bound, m/s^3.
        lon_jerk_abs: |longitudinal jerk| bound, m/s^3.
        yaw_acc_abs: |yaw acceleration| bound, rad/s^2.
        yaw_rate_abs: |yaw rate| bound, rad/s.
    """

    lon_acc_min: float = -4.05
    lon_acc_max: float = 2.40
    lat_acc_abs: float = 4.89
    jerk_abs: float = 8.37
    lon_jerk_abs: float = 4.13
    yaw_acc_abs: float = 1.93
    yaw_rate_abs: float = 0.95


@dataclass(frozen=True)
class ComfortConfig:
    """How comfort is computed.

    Attributes:
        bounds: the six bounds.
        chunk: samples per chunk (``per_step = 20``); a trailing partial chunk is dropped,
            a route with at most ``chunk`` samples is one chunk.
        window, order: Savitzky-Golay window length and polynomial order (7, 2).
        sample_dt_s: time between the samples B2D assumes (0.1 s); ticks are taken
            every ``round(sample_dt_s / tick_dt)`` samples to match it.
        yaw_acc_is_yaw_rate: reproduce B2D's code, which checks the smoothed yaw rate
            (not its derivative) against the yaw-acceleration bound.
        yaw_rate_in_degrees: convert yaw rate to deg/s before checking, as CARLA's
            angular velocity is (reproduces B2D's numbers; physically odd).
    """

    bounds: ComfortBounds = ComfortBounds()
    chunk: int = 20
    window: int = 7
    order: int = 2
    sample_dt_s: float = 0.1
    yaw_acc_is_yaw_rate: bool = True
    yaw_rate_in_degrees: bool = False


BENCH2DRIVE_COMFORT = ComfortConfig()
"""The default: Bench2Drive's code as written, yaw rate in rad/s."""


# --------------------------------------------------------------------------- savgol


def _deriv_matrix(at: np.ndarray, order: int, deriv: int) -> np.ndarray:
    """(P, order+1) matrix: coefficients c -> d^deriv/du^deriv of sum c_k u^k at ``at``."""
    mat = np.zeros((at.shape[0], order + 1))
    for k in range(deriv, order + 1):
        mat[:, k] = math.factorial(k) / math.factorial(k - deriv) * at ** (k - deriv)
    return mat


def savgol(
    x: np.ndarray, window: int, order: int, deriv: int = 0, delta: float = 1.0
) -> np.ndarray:
    """Savitzky-Golay filter along the last axis; edges fitted like scipy's ``mode='interp'``.

    Args:
        x: (..., N) samples, N >= window.
        window: odd window length.
        order: polynomial order, < window.
        deriv: derivative order.
        delta: sample spacing, s (derivatives are scaled by ``1 / delta**deriv``).

    Returns:
        (..., N) filtered signal (or its derivative).
    """
    x = np.asarray(x, dtype=float)
    n, half = x.shape[-1], window // 2
    if n < window:
        raise ValueError(f"savgol needs at least {window} samples, got {n}")
    pos = np.arange(window, dtype=float) - half  # (W,) offsets from the window centre
    pinv = np.linalg.pinv(np.vander(pos, order + 1, increasing=True))  # (order+1, W)
    # (..., N-W+1, order+1): least-squares polynomial of every window
    coefs = np.lib.stride_tricks.sliding_window_view(x, window, axis=-1) @ pinv.T
    scale = 1.0 / delta**deriv
    out = np.empty_like(x)
    out[..., half : n - half] = coefs @ _deriv_matrix(np.zeros(1), order, deriv)[0] * scale
    out[..., :half] = coefs[..., 0, :] @ _deriv_matrix(pos[:half], order, deriv).T * scale
    out[..., n - half :] = (
        coefs[..., -1, :] @ _deriv_matrix(pos[half + 1 :], order, deriv).T * scale
    )
    return out


# --------------------------------------------------------------------------- comfort


def _samples(extras: Mapping[str, Any]) -> dict[str, np.ndarray] | None:
    raw = extras.get("ego_samples")
    if not raw or not raw.get("t"):
        return None
    return {k: np.asarray(v, dtype=float) for k, v in raw.items()}


def _tick_dt(t: np.ndarray) -> float:
    return float(np.median(np.diff(t))) if t.shape[0] > 1 else 0.0


def _chunks_ok(sig: dict[str, np.ndarray], cfg: ComfortConfig) -> np.ndarray:
    """(K, C) chunked signals -> (K,) bool: every smoothed sample inside every bound."""
    w, o, dt, b = cfg.window, cfg.order, cfg.sample_dt_s, cfg.bounds
    yaw, ax, ay = sig["yaw"], sig["ax"], sig["ay"]
    lon_raw = ax * np.cos(yaw) + ay * np.sin(yaw)  # a . forward
    lat_raw = ax * np.sin(yaw) - ay * np.cos(yaw)  # a . right (CARLA's +y is right)
    lon_acc = savgol(lon_raw, w, o)
    lat_acc = savgol(lat_raw, w, o)
    acc_norm = savgol(np.hypot(ax, ay), w, o)
    jerk = savgol(acc_norm, w, o, deriv=1, delta=dt)
    lon_jerk = savgol(lon_acc, w, o, deriv=1, delta=dt)
    rate = np.unwrap(sig["yaw_rate"], axis=-1)
    if cfg.yaw_rate_in_degrees:
        rate = np.degrees(rate)
    yaw_rate = savgol(rate, w, o)
    yaw_acc = savgol(yaw_rate, w, o, deriv=0 if cfg.yaw_acc_is_yaw_rate else 1, delta=dt)
    inside = (
        (lon_acc > b.lon_acc_min)
        & (lon_acc < b.lon_acc_max)
        & (np.abs(lat_acc) < b.lat_acc_abs)
        & (np.abs(jerk) < b.jerk_abs)
        & (np.abs(lon_jerk) < b.lon_jerk_abs)
        & (np.abs(yaw_acc) < b.yaw_acc_abs)
        & (np.abs(yaw_rate) < b.yaw_rate_abs)
    )
    return inside.all(axis=-1)


def comfort_score(
    ego_samples: Mapping[str, Sequence[float]], cfg: ComfortConfig = BENCH2DRIVE_COMFORT
) -> float:
    """Fraction of comfortable chunks of one route, in [0, 1] (NaN if too few samples).

    Args:
        ego_samples: the ``extras["ego_samples"]`` dict (keys t, yaw, ax, ay, yaw_rate).
        cfg: comfort configuration.
    """
    keys = ("yaw", "ax", "ay", "yaw_rate")
    t = np.asarray(ego_samples["t"], dtype=float)
    tick = _tick_dt(t)
    stride = max(1, round(cfg.sample_dt_s / tick)) if tick > 0 else 1
    sig = {k: np.asarray(ego_samples[k], dtype=float)[::stride] for k in keys}
    n = sig["yaw"].shape[0]
    if n < cfg.window:
        return math.nan
    size = cfg.chunk if n > cfg.chunk else n
    n_chunks = n // size  # the trailing partial chunk is dropped
    chunked = {k: v[: n_chunks * size].reshape(n_chunks, size) for k, v in sig.items()}
    return float(_chunks_ok(chunked, cfg).mean())


# --------------------------------------------------------------------------- prediction


def prediction_errors(
    pred_t: Sequence[float],
    pred_xy: np.ndarray,
    track_t: Sequence[float],
    track_xy: np.ndarray,
) -> tuple[float, float] | None:
    """Closed-loop ADE and FDE of one predicted trajectory against what the actor did.

    The actual position at each predicted time is linearly interpolated in the actor's
    observed track.

    Args:
        pred_t: (T,) simulation times of the predicted positions, s.
        pred_xy: (T, 2) predicted world-frame positions, m.
        track_t: (M,) increasing times of the actor's observed positions, s.
        track_xy: (M, 2) observed world-frame positions, m.

    Returns:
        ``(ade, fde)`` in m, or None when the prediction is empty or its horizon reaches
        outside the observed track (the actor left or the route ended): such a
        prediction cannot be scored over its full horizon.
    """
    pt = np.asarray(pred_t, dtype=float)
    pxy = np.asarray(pred_xy, dtype=float).reshape(-1, 2)
    tt = np.asarray(track_t, dtype=float)
    txy = np.asarray(track_xy, dtype=float).reshape(-1, 2)
    if pt.shape[0] == 0 or tt.shape[0] == 0 or pt.shape[0] != pxy.shape[0]:
        return None
    eps = 1e-6
    if pt.min() < tt[0] - eps or pt.max() > tt[-1] + eps:
        return None
    actual = np.stack([np.interp(pt, tt, txy[:, 0]), np.interp(pt, tt, txy[:, 1])], axis=1)
    err = np.linalg.norm(pxy - actual, axis=1)  # (T,)
    return float(err.mean()), float(err[-1])


def score_predictions(
    predictions: Sequence[tuple[int, Sequence[float], np.ndarray]],
    tracks: Mapping[int, tuple[Sequence[float], np.ndarray]],
) -> dict[str, Any]:
    """The ``extras["prediction"]`` dict for a route.

    Args:
        predictions: ``(actor_id, pred_t (T,), pred_xy (T, 2))`` per published prediction.
        tracks: ``actor_id -> (t (M,), xy (M, 2))`` observed positions of the actors.
    """
    ade: list[float] = []
    fde: list[float] = []
    incomplete = 0
    for actor_id, pt, pxy in predictions:
        track = tracks.get(actor_id)
        res = None if track is None else prediction_errors(pt, pxy, track[0], track[1])
        if res is None:
            incomplete += 1
            continue
        ade.append(res[0])
        fde.append(res[1])
    return {"ade": ade, "fde": fde, "n_incomplete": incomplete}


# --------------------------------------------------------------------------- per route / run


def extras_values(
    extras: Mapping[str, Any], cfg: ComfortConfig = BENCH2DRIVE_COMFORT
) -> dict[str, float]:
    """The :data:`EXTRA_COLUMNS` values of one route's extras (NaN where data is missing).

    A ``"summary"`` entry (from :func:`compact_extras`) is used as is; otherwise the
    values are computed from the raw ``ego_samples`` / ``prediction`` entries.
    """
    out = dict.fromkeys(EXTRA_COLUMNS, math.nan)
    summary = extras.get("summary")
    if isinstance(summary, Mapping):
        for k in EXTRA_COLUMNS:
            v = summary.get(k)
            out[k] = math.nan if v is None else float(v)
        return out
    sig = _samples(extras)
    if sig is not None:
        tick = _tick_dt(sig["t"])
        if "speed" in sig:
            out["mean_speed_mps"] = float(sig["speed"].mean())
            stopped = np.count_nonzero(sig["speed"] < STOPPED_SPEED_MPS)
            out["time_stopped_s"] = float(stopped * tick)
        if {"yaw", "ax", "ay", "yaw_rate"} <= sig.keys():
            out["comfort_pct"] = 100.0 * comfort_score(extras["ego_samples"], cfg)
    pred = extras.get("prediction")
    if pred:
        n = len(pred.get("ade", ()))
        out["n_predictions"] = float(n)
        if n:
            out["ade_m"] = float(np.mean(pred["ade"]))
            out["fde_m"] = float(np.mean(pred["fde"]))
    if "scenario_count" in extras:
        out["scenario_count"] = float(extras["scenario_count"])
    return out


def route_extras(result: RouteResult, cfg: ComfortConfig = BENCH2DRIVE_COMFORT) -> dict[str, float]:
    """:func:`extras_values` of a route record."""
    return extras_values(result.extras, cfg)


def compact_extras(
    extras: Mapping[str, Any], cfg: ComfortConfig = BENCH2DRIVE_COMFORT
) -> dict[str, Any]:
    """``extras`` with the raw per-tick / per-prediction lists replaced by ``"summary"``.

    The runner should store this in ``RouteResult.extras``: raw samples of a 25-minute
    route are megabytes, and ``results.json`` is rewritten after every route. NaN
    values become None (strict JSON). Other keys are kept.
    """
    out = {k: v for k, v in extras.items() if k not in RAW_KEYS}
    values = extras_values(extras, cfg)
    summary: dict[str, float | None] = {
        k: (None if math.isnan(v) else v) for k, v in values.items()
    }
    pred = extras.get("prediction")
    if pred:
        summary["n_incomplete"] = float(pred.get("n_incomplete", 0))
    out["summary"] = summary
    return out


RAW_KEYS = ("ego_samples", "prediction")
"""The raw (per-tick / per-prediction) extras keys that :func:`compact_extras` summarises."""


def compact_result(result: RouteResult, cfg: ComfortConfig = BENCH2DRIVE_COMFORT) -> RouteResult:
    """``result`` with :func:`compact_extras` applied (itself if it holds no raw lists)."""
    if not any(k in result.extras for k in RAW_KEYS):
        return result
    return dataclasses.replace(result, extras=compact_extras(result.extras, cfg))


def _nanmean(values: list[float]) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return sum(vals) / len(vals) if vals else math.nan


def aggregate_extras(per_route: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """Run-level extras: means over routes (NaN-skipping), ADE/FDE pooled over all
    predictions (weighted by ``n_predictions``), counts summed."""
    col = {k: [float(r.get(k, math.nan)) for r in per_route] for k in EXTRA_COLUMNS}
    out = {k: _nanmean(col[k]) for k in ("mean_speed_mps", "time_stopped_s", "comfort_pct")}
    n = [0.0 if math.isnan(v) else v for v in col["n_predictions"]]
    total = sum(n)
    for key in ("ade_m", "fde_m"):
        pairs = [(v, w) for v, w in zip(col[key], n) if w > 0 and not math.isnan(v)]
        weight = sum(w for _, w in pairs)
        out[key] = sum(v * w for v, w in pairs) / weight if pairs else math.nan
    has_pred = any(not math.isnan(v) for v in col["n_predictions"])
    out["n_predictions"] = total if has_pred else math.nan
    sc = [v for v in col["scenario_count"] if not math.isnan(v)]
    out["scenario_count"] = float(sum(sc)) if sc else math.nan
    return out
