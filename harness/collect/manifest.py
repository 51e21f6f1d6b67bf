"""The manifest of a collection: what was recorded, how, with which code, and how far.

``manifest.json`` (JSON at the edge; built and read here only)::

    format_version, suite, agent, frames_per_second, horizon, sim_hz, sensors (the recorded
    declarations), perturb (the recovery perturbations' settings, or null), augment (the
    shifted twins' settings, or null),
    frames_per_shard, jpeg_quality, bev (stored grid), lidar_keep,
    code_version (git commit, "+dirty" with local changes), created, updated,
    routes: {route_id: {status: complete|failed, frames, bytes, shards, seed, town, weather,
             daytime, drive_status, route_completion, truncated, wall_s, failure,
             perturbations, dropped, collided (with perturb: started, frame times not
             written, 1 if a collision ended the recording), twins (with augment: made)}},
    counts: {routes, frames, bytes}        # over complete routes

A route is ``complete`` once its data is in place; ``failed`` routes (the world, a sensor
or the agent raised) hold no data and are collected again by a resumed run. Settings that
change the data (rate, horizon, sensors, agent, suite, perturbations, twins) must match to resume.
"""

from __future__ import annotations

import datetime as dt
import subprocess
from pathlib import Path
from typing import Any

from harness.collect.storage import FORMAT_VERSION, LIDAR_KEEP, StorageError
from metrics.records import RouteResult

COMPLETE = "complete"
FAILED = "failed"
RESUME_KEYS = ("suite", "agent", "frames_per_second", "horizon", "sim_hz", "sensors", "perturb",
               "augment", "navigator", "world")
"""Manifest settings a resumed collection must share."""


def code_version() -> str:
    """The git commit of the code that collects (``+dirty`` with uncommitted changes),
    or ``unknown`` outside a git checkout."""
    repo = Path(__file__).resolve().parents[2]
    try:
        rev = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=repo,
                             capture_output=True, text=True, timeout=10, check=True).stdout
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=repo, capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return rev.strip() + ("+dirty" if dirty.strip() else "")


def _now() -> str:
    return dt.datetime.now(dt.UTC).isoformat(timespec="seconds")


def new_manifest(suite: str, agent: str, frames_per_second: float, horizon: int,
                 sim_hz: float, sensors: list[dict[str, Any]], frames_per_shard: int,
                 jpeg_quality: int, perturb: dict[str, Any] | None = None,
                 augment: dict[str, Any] | None = None,
                 navigator: dict[str, Any] | None = None,
                 world: str | None = None) -> dict[str, Any]:
    """A manifest with no route yet (``perturb``, ``augment``: their settings as JSON;
    ``navigator``: the labels' ``NavigatorConfig`` fields that differ from the default, None
    for none, so older manifests resume as before; ``world``: the world version, None for
    the default ``v1``, for the same reason)."""
    now = _now()
    return {
        "format_version": FORMAT_VERSION, "suite": suite, "agent": agent,
        "frames_per_second": float(frames_per_second), "horizon": int(horizon),
        "sim_hz": float(sim_hz), "sensors": [dict(s) for s in sensors],
        "perturb": None if perturb is None else dict(perturb),
        "augment": None if augment is None else dict(augment),
        "navigator": None if navigator is None else dict(navigator), "world": world,
        "frames_per_shard": int(frames_per_shard), "jpeg_quality": int(jpeg_quality),
        "bev": {"x_min": -10.0, "x_max": 70.0, "y_min": -40.0, "y_max": 40.0,
                "resolution": 0.25, "channels": ["road", "lane_line", "unavailable"]},
        "lidar_keep": [list(r) for r in LIDAR_KEEP], "code_version": code_version(),
        "created": now, "updated": now, "routes": {},
        "counts": {"routes": 0, "frames": 0, "bytes": 0},
    }


def check_resumable(old: dict[str, Any], new: dict[str, Any], where: Path) -> None:
    """Raise :class:`StorageError` naming the first setting that differs."""
    for key in RESUME_KEYS:
        if old.get(key) != new.get(key):
            raise StorageError(f"{where} was collected with a different {key} "
                               f"({old.get(key)!r}, now {new.get(key)!r}); use another --out")


def complete_routes(manifest: dict[str, Any]) -> list[str]:
    """Ids of the routes whose data is complete, in manifest order."""
    return [r for r, e in manifest["routes"].items() if e.get("status") == COMPLETE]


def record_route(manifest: dict[str, Any], result: RouteResult, seed: int) -> dict[str, Any]:
    """Enter one route's outcome (from :func:`~harness.collect.collector.collect_episode`)
    into ``manifest`` (in place) and return its entry."""
    info = result.extras.get("collect")
    entry: dict[str, Any] = {
        "seed": int(seed), "town": result.town, "weather": result.weather,
        "daytime": result.daytime, "drive_status": result.status.value,
        "route_completion": round(float(result.route_completion), 3),
        "wall_s": round(float(result.duration_system_s), 3),
    }
    if info is None:
        entry.update(status=FAILED, failure=result.extras.get("failure", "unknown"))
    else:
        entry.update(status=COMPLETE, frames=int(info["frames"]), bytes=int(info["bytes"]),
                     shards=int(info["shards"]), truncated=bool(info["truncated"]))
        entry.update({k: int(info[k]) for k in ("perturbations", "dropped", "collided", "twins")
                      if k in info})
    manifest["routes"][result.route_id] = entry
    done = [manifest["routes"][r] for r in complete_routes(manifest)]
    manifest["counts"] = {"routes": len(done), "frames": sum(e["frames"] for e in done),
                          "bytes": sum(e["bytes"] for e in done)}
    manifest["updated"] = _now()
    return entry
