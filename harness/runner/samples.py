"""Per-tick samples a route record carries to metrics, in :mod:`metrics.extras`'s schema.

- ``ego_samples``: one entry per tick, ``t, speed, yaw, ax, ay, yaw_rate`` (world-frame
  acceleration from the ego's longitudinal and lateral acceleration);
- ``prediction``: closed-loop ADE/FDE of every trajectory the agent published, against the
  actor's observed track (:func:`metrics.extras.prediction_errors`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

_DIGITS = 6
"""Decimals kept in the JSON samples (1 micro-unit: far below any metric's resolution)."""
MATCH_RADIUS_M = 4.0
"""How far a prediction's first point may be from the vehicle it is matched to, m (one
prediction step of 0.25 s at 16 m/s)."""
_VEHICLE_CLASSES = (0, 2, 3)
"""ActorClass VEHICLE, PARKED, BICYCLE: what an agent's vehicle predictions may refer to."""
_EPS = 1e-6
"""Time tolerance at the ends of a track, s (:func:`metrics.extras.prediction_errors`)."""


class Samples:
    """Accumulates ego samples, published predictions and the predicted actors' tracks."""

    def __init__(self) -> None:
        self.ego: dict[str, list[float]] = {k: [] for k in ("t", "speed", "yaw", "ax", "ay",
                                                            "yaw_rate")}
        self.predictions: list[tuple[int, np.ndarray, np.ndarray]] = []
        self.tracks: dict[int, tuple[list[float], list[tuple[float, float]]]] = {}

    def add_state(self, state: Any) -> None:
        """Record the ego of ``state`` and the positions of every tracked actor."""
        e = state.ego
        c, s = math.cos(e.yaw), math.sin(e.yaw)
        a_lon, a_lat = e.acceleration, e.lateral_acceleration
        row = (state.t, e.speed, e.yaw, a_lon * c - a_lat * s, a_lon * s + a_lat * c,
               e.yaw_rate)
        if self.ego["t"] and state.t <= self.ego["t"][-1]:
            return  # the same tick twice (the reset state, then an unchanged one)
        for key, value in zip(self.ego, row):
            self.ego[key].append(round(float(value), _DIGITS))
        self._track(state)

    def _track(self, state: Any) -> None:
        if not self.tracks:
            return
        ids = state.actors.id
        for i in np.flatnonzero(np.isin(ids, list(self.tracks))):
            times, xy = self.tracks[int(ids[i])]
            times.append(float(state.t))
            xy.append((float(state.actors.x[i]), float(state.actors.y[i])))

    def add_predictions(self, t: float, predictions: dict[int, tuple[np.ndarray, np.ndarray]],
                        state: Any) -> None:
        """Keep the predictions published at time ``t`` (while ``state`` is current).

        A key that is no actor id of ``state`` nor of an earlier prediction (a
        sensors-track agent cannot know ids and
        publishes its own detection keys) is matched to the nearest moving or parked
        vehicle within :data:`MATCH_RADIUS_M` of the prediction's first point; a
        prediction with no such vehicle is dropped (it cannot be scored).
        """
        ids = state.actors.id
        known = set(ids.tolist())
        resolved: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for key, (times, xy) in predictions.items():
            is_id = key in known or key in self.tracks
            actor_id = key if is_id else _nearest_vehicle(state, np.asarray(xy)[0])
            if actor_id is not None and actor_id not in resolved:
                resolved[actor_id] = (times, xy)
        new = [a for a in resolved if a not in self.tracks]
        for actor_id in new:
            self.tracks[actor_id] = ([], [])
        for actor_id, (times, xy) in resolved.items():
            self.predictions.append((actor_id, times, xy))
        if new:  # start their tracks at the current state
            for i in np.flatnonzero(np.isin(ids, new)):
                self.tracks[int(ids[i])][0].append(float(state.t))
                self.tracks[int(ids[i])][1].append((float(state.actors.x[i]),
                                                    float(state.actors.y[i])))

    def prediction_summary(self) -> dict[str, Any]:
        """``{"ade": [...], "fde": [...], "n_incomplete": n}`` over every prediction.

        The same numbers as :func:`metrics.extras.score_predictions` (each prediction
        scored by :func:`metrics.extras.prediction_errors`: linear interpolation in the
        actor's track, incomplete when its horizon leaves the track), vectorised over
        the predictions of each actor with one horizon length: an agent publishing every
        tick makes ~10^5 predictions per route.
        """
        groups: dict[tuple[int, int], list[int]] = {}
        for k, (actor_id, times, _) in enumerate(self.predictions):
            groups.setdefault((actor_id, len(times)), []).append(k)
        ade = np.full(len(self.predictions), np.nan)
        fde = np.full(len(self.predictions), np.nan)
        for (actor_id, horizon), ks in groups.items():
            track_t, track_xy = self.tracks.get(actor_id, ([], []))
            if horizon == 0 or not track_t:
                continue
            tt = np.asarray(track_t)  # (M,)
            txy = np.asarray(track_xy).reshape(-1, 2)  # (M, 2)
            pt = np.stack([self.predictions[k][1] for k in ks])  # (K, T)
            pxy = np.stack([self.predictions[k][2] for k in ks])  # (K, T, 2)
            ok = (pt.min(axis=1) >= tt[0] - _EPS) & (pt.max(axis=1) <= tt[-1] + _EPS)  # (K,)
            ax = np.interp(pt.ravel(), tt, txy[:, 0]).reshape(pt.shape)
            ay = np.interp(pt.ravel(), tt, txy[:, 1]).reshape(pt.shape)
            err = np.linalg.norm(pxy - np.stack([ax, ay], axis=-1), axis=-1)  # (K, T)
            idx = np.asarray(ks)[ok]
            ade[idx] = err[ok].mean(axis=1)
            fde[idx] = err[ok, -1]
        done = ~np.isnan(ade)
        return {"ade": [round(float(v), _DIGITS) for v in ade[done]],
                "fde": [round(float(v), _DIGITS) for v in fde[done]],
                "n_incomplete": int((~done).sum())}

    def extras(self) -> dict[str, Any]:
        """The JSON-safe extras of the record."""
        out: dict[str, Any] = {"ego_samples": {k: list(v) for k, v in self.ego.items()}}
        if self.predictions:
            out["prediction"] = self.prediction_summary()
        return out


def _nearest_vehicle(state: Any, point: np.ndarray) -> int | None:
    """Id of the vehicle nearest to ``point`` (2,) within :data:`MATCH_RADIUS_M`, or None."""
    a = state.actors
    mask = np.isin(a.cls, _VEHICLE_CLASSES)
    if not mask.any():
        return None
    d = np.hypot(a.x[mask] - point[0], a.y[mask] - point[1])
    k = int(np.argmin(d))
    return int(a.id[mask][k]) if d[k] <= MATCH_RADIUS_M else None
