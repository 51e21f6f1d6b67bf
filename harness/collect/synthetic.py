"""A collection of random frames, laid out exactly as ``ib-collect`` writes one.

For tests and benchmarks of the storage, the loader and the trainer without driving a
route. Not training data (see :func:`harness.collect.sample.random_frame`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

import numpy as np

from harness.collect.collector import recorded_sensors
from harness.collect.manifest import new_manifest, record_route
from harness.collect.sample import FrameSample, random_frame
from harness.collect.storage import RouteWriter, rebuild_index, write_json_atomic
from metrics.records import RouteResult, RouteStatus


def write_random_collection(root: str | Path, frames_per_route: tuple[int, ...] = (3,),
                            horizon: int = 20, frames_per_shard: int = 2,
                            telephoto: bool = False,
                            hazard: Callable[[int, int], tuple[int, int, float]] | None = None
                            ) -> list[FrameSample]:
    """Write routes ``"0"``, ``"1"``, ... of random frames into ``root``; each route's last
    frame has no future (as at a route end); with ``telephoto`` each frame also has a random
    480x288 telephoto image, last (as ``ib-collect --telephoto`` records); ``hazard(route,
    index)`` gives a frame's ``(hazard_kind, hazard_state, hazard_distance)`` (default: a red
    light 12.5 m ahead). Returns the frames written."""
    root = Path(root)
    m = new_manifest("random", "none", 4.0, horizon, 20.0, recorded_sensors(telephoto),
                     frames_per_shard, 90)
    frames = []
    for r, n in enumerate(frames_per_route):
        w = RouteWriter(root, str(r), frames_per_shard=frames_per_shard)
        for i in range(n):
            f = random_frame(seed=10 * r + i, route=str(r), index=i, horizon=horizon)
            if telephoto:
                tel = np.random.default_rng(i).integers(0, 256, (288, 480, 3), np.uint8)
                f = dataclasses.replace(f, rgb=(*f.rgb, tel))
            if hazard is not None:
                kind, state, dist = hazard(r, i)
                f = dataclasses.replace(f, hazard_kind=kind, hazard_state=state,
                                        hazard_distance=dist)
            if i == n - 1:
                f = dataclasses.replace(f, ego_future_valid=np.zeros(horizon, bool))
            w.add(f)
            frames.append(f)
        s = w.close()
        res = RouteResult(str(r), 0, RouteStatus.COMPLETED, (), 100.0, 50.0, 0.25 * n, 1.0,
                          "town01", "Clear", "Noon",
                          {"collect": {"frames": s.frames, "bytes": s.bytes, "shards": s.shards,
                                       "truncated": False}})
        record_route(m, res, seed=r)
    write_json_atomic(root / "manifest.json", m)
    rebuild_index(root, [str(r) for r in range(len(frames_per_route))])
    return frames
