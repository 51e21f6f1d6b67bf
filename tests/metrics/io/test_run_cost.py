"""write_run stays cheap when the runner hands it raw per-tick extras.

The slow variant measures Longest6 x 3 scale (108 records of 6000 ticks = 300 s at 20 Hz)
and prints the figures quoted in docs/metrics.md:
``.venv/bin/pytest -q -s -m slow tests/metrics/io/test_run_cost.py``.
"""

import json
import time

import numpy as np
import pytest

from metrics.extras import compact_result, extras_values
from metrics.io.leaderboard_json import RunMeta, checkpoint_dict, jsonable
from metrics.io.run import read_run, write_run
from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus


def _results(n_routes, ticks, seed=0):
    rng = np.random.default_rng(seed)
    ev = (Event(EventKind.COLLISION_VEHICLE, 3.0, (1.0, 2.0, 0.0), 5, ActorKind.VEHICLE),)
    out = []
    for i in range(n_routes):
        t = np.arange(ticks) * 0.05
        samples = {"t": t.tolist(), "speed": rng.uniform(0, 10, ticks).tolist(),
                   "yaw": np.zeros(ticks).tolist(), "ax": rng.normal(0, 1, ticks).tolist(),
                   "ay": rng.normal(0, 0.5, ticks).tolist(), "yaw_rate": np.zeros(ticks).tolist()}
        out.append(RouteResult(str(i % 36), i // 36, RouteStatus.COMPLETED, ev, 90.0, 1545.0,
                               ticks * 0.05, 60.0, "town01", "Wet", "Noon",
                               {"ego_samples": samples, "scenario_count": 5}))
    return out


def _measure(tmp_path, n_routes, ticks):
    raw = _results(n_routes, ticks)
    raw_mb = len(json.dumps(jsonable(checkpoint_dict(raw, RunMeta("a", "s", "lb1", 3,
                                                                  n_routes))))) / 1e6
    t0 = time.perf_counter()
    write_run(tmp_path, raw, agent="a", suite="s", profile="longest6", repetitions=3,
              total_routes=n_routes)
    seconds = time.perf_counter() - t0
    compact_mb = (tmp_path / "results.json").stat().st_size / 1e6
    back, _ = read_run(tmp_path)
    assert [extras_values(r.extras) for r in back] == [extras_values(r.extras) for r in raw]
    assert back == [compact_result(r) for r in raw]
    return seconds, raw_mb, compact_mb


def test_write_run_compacts_raw_extras(tmp_path):
    seconds, raw_mb, compact_mb = _measure(tmp_path, 6, 400)
    assert compact_mb < raw_mb / 5


@pytest.mark.slow
def test_write_run_cost_longest6_scale(tmp_path):
    seconds, raw_mb, compact_mb = _measure(tmp_path, 108, 6000)
    print(f"\nwrite_run(108 records x 6000 ticks, raw extras): {seconds:.2f} s; "
          f"results.json {compact_mb:.2f} MB compact vs {raw_mb:.1f} MB if raw were kept")
    assert seconds < 10.0
