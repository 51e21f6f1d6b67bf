"""The validating loader of route suite files.

A suite file is JSON with this schema (version 1)::

    {
      "version": 1,                       # schema version, must be 1
      "suite": "smoke",                   # suite name (matches the file stem for shipped suites)
      "description": "...",               # optional, free text
      "default_profile": "lb1",           # scoring profile of routes that don't name one
      "generator": {...},                 # optional: how routes.generate made it (free form)
      "routes": [
        {
          "route_id": "0",                # unique string within the suite
          "town": "town03",               # town01 ... town10
          "keypoints": [[x, y], ...],     # >= 2 world points, m
          "weather": "Clear",             # one of routes.spec.ALL_WEATHERS
          "daytime": "Noon",              # one of routes.spec.DAYTIMES
          "traffic_density": 0.5,         # 0..1 (1 = a vehicle at every spawn point)
          "pedestrian_density": 0.5,      # 0..1
          "scenarios": [                  # optional, default []
            {"kind": "leading_brake", "trigger_s": 40.0, "params": {"decel": 6.0}}
          ],
          "profile": "longest6",          # optional, default: the suite's default_profile
          "seed": 1234,                   # int >= 0; repetition k runs with seed + k
          "stats": {"length_m": 180.2, "keypoint_length_m": 178.9,
                    "intersections": 2}   # optional, informational (routes.generate)
        }
      ]
    }

Every error is a :class:`SuiteError` whose message is one line naming the file, the
route id and the field, e.g. ``smoke.json: route '2': field 'weather': 'Sunny' is not
one of Clear, Cloudy, ...``. Unknown keys are errors too (a typo never passes silently).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from metrics.profiles import PROFILE_NAMES
from routes.spec import ALL_WEATHERS, DAYTIMES, RouteSpec, ScenarioSpec

SCHEMA_VERSION = 1
"""The only schema version this loader reads."""

TOWN_PATTERN = re.compile(r"town(0[1-9]|10)")
"""Town names of the contract: ``town01`` ... ``town10``."""

SCENARIO_KINDS = (
    "leading_brake",
    "pedestrian_behind_parked",
    "pedestrian_in_turn",
    "lane_obstacle",
    "red_light_runner",
    "unsignalised_crossing",
)
"""Scenario event kinds a route may place (CARLA Scenarios 1-10 analogues, see
``routes.spec.ScenarioSpec``): a braking leading vehicle (S2/S5), a pedestrian emerging
from behind a parked car (S3), a cyclist or pedestrian in the ego's turn (S4), an
obstacle in the lane needing a lane change (S6-like), a vehicle running a red light
across the ego's path (S7-S9), crossing traffic at an unsignalised junction (S10)."""

_TOP_KEYS = {"version", "suite", "description", "default_profile", "generator", "routes"}
_ROUTE_KEYS = {
    "route_id", "town", "keypoints", "weather", "daytime", "traffic_density",
    "pedestrian_density", "scenarios", "profile", "seed", "stats",
}
_ROUTE_REQUIRED = ("route_id", "town", "keypoints", "weather", "daytime",
                   "traffic_density", "pedestrian_density", "seed")
_SCENARIO_KEYS = {"kind", "trigger_s", "params"}
_STATS_KEYS = {"length_m", "keypoint_length_m", "intersections"}


class SuiteError(ValueError):
    """A suite file that cannot be read or does not follow the schema (one-line message)."""


@dataclass(frozen=True)
class RouteStats:
    """What the generator measured on a route's dense plan.

    Attributes:
        length_m: dense route length (1 m lane-graph plan), m.
        intersections: number of distinct junctions the dense route passes through.
        keypoint_length_m: length of the keypoint polyline, m (LB1's ``route_length``).
    """

    length_m: float
    intersections: int
    keypoint_length_m: float | None = None


@dataclass(frozen=True)
class Suite:
    """A validated suite.

    Attributes:
        name: the suite name.
        version: schema version (1).
        default_profile: scoring profile of routes that don't name one.
        description: free text.
        routes: the routes, in file order (the route index is the position here).
        stats: route_id -> :class:`RouteStats`, for routes whose entry has ``stats``.
        source: the file it was read from ('' when parsed from memory).
    """

    name: str
    version: int
    default_profile: str
    description: str
    routes: tuple[RouteSpec, ...]
    stats: Mapping[str, RouteStats]
    source: str = ""

    def route_ids(self) -> tuple[str, ...]:
        """The route ids, in suite order."""
        return tuple(r.route_id for r in self.routes)

    def subset(self, route_ids: list[str] | tuple[str, ...]) -> Suite:
        """The suite restricted to ``route_ids`` (kept in suite order).

        Raises:
            SuiteError: an id is not in the suite (the message lists the valid ids).
        """
        known = self.route_ids()
        unknown = [r for r in route_ids if r not in known]
        if unknown:
            raise SuiteError(
                f"{self.source or self.name}: unknown route id(s) {', '.join(unknown)}; "
                f"valid ids: {_short_list(known)}"
            )
        wanted = set(route_ids)
        kept = tuple(r for r in self.routes if r.route_id in wanted)
        return Suite(self.name, self.version, self.default_profile, self.description, kept,
                     {k: v for k, v in self.stats.items() if k in wanted}, self.source)


def _short_list(items: tuple[str, ...], limit: int = 12) -> str:
    shown = ", ".join(items[:limit])
    return shown + (f", ... ({len(items)} in all)" if len(items) > limit else "")


class _Ctx:
    """Builds the one-line error prefix: file, route id, field."""

    def __init__(self, source: str, route_id: str | None = None):
        self.source = source
        self.route_id = route_id

    def fail(self, field: str | None, problem: str) -> SuiteError:
        parts = [self.source]
        if self.route_id is not None:
            parts.append(f"route {self.route_id!r}")
        if field is not None:
            parts.append(f"field {field!r}")
        return SuiteError(": ".join(parts) + ": " + problem)


def _number(ctx: _Ctx, field: str, value: Any, lo: float | None = None,
            hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ctx.fail(field, f"{value!r} is not a number")
    x = float(value)
    if not math.isfinite(x):
        raise ctx.fail(field, f"{value!r} is not finite")
    if (lo is not None and x < lo) or (hi is not None and x > hi):
        raise ctx.fail(field, f"{value!r} is outside [{lo}, {hi}]")
    return x


def _choice(ctx: _Ctx, field: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        raise ctx.fail(field, f"{value!r} is not one of {', '.join(choices)}")
    return value


def _keys(ctx: _Ctx, field: str | None, obj: Any, allowed: set[str],
          required: tuple[str, ...] = ()) -> dict:
    if not isinstance(obj, dict):
        raise ctx.fail(field, f"expected an object, got {type(obj).__name__}")
    extra = sorted(set(obj) - allowed)
    if extra:
        raise ctx.fail(field, f"unknown key(s) {', '.join(extra)}; "
                              f"allowed: {', '.join(sorted(allowed))}")
    for key in required:
        if key not in obj:
            raise ctx.fail(key, "is missing")
    return obj


def _keypoints(ctx: _Ctx, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, list) or len(value) < 2:
        raise ctx.fail("keypoints", "must be a list of at least 2 [x, y] points")
    points = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise ctx.fail(f"keypoints[{i}]", f"{p!r} is not an [x, y] pair")
        points.append((_number(ctx, f"keypoints[{i}]", p[0]),
                       _number(ctx, f"keypoints[{i}]", p[1])))
    return tuple(points)


def _scenarios(ctx: _Ctx, value: Any) -> tuple[ScenarioSpec, ...]:
    if not isinstance(value, list):
        raise ctx.fail("scenarios", "must be a list")
    out = []
    for i, sc in enumerate(value):
        field = f"scenarios[{i}]"
        _keys(ctx, field, sc, _SCENARIO_KEYS, ())
        for key in ("kind", "trigger_s"):
            if key not in sc:
                raise ctx.fail(f"{field}.{key}", "is missing")
        kind = _choice(ctx, f"{field}.kind", sc["kind"], SCENARIO_KINDS)
        trigger = _number(ctx, f"{field}.trigger_s", sc["trigger_s"], lo=0.0)
        params = sc.get("params", {})
        if not isinstance(params, dict):
            raise ctx.fail(f"{field}.params", "must be an object")
        for name, v in params.items():
            if not isinstance(v, str | bool):
                _number(ctx, f"{field}.params.{name}", v)
        out.append(ScenarioSpec(kind=kind, trigger_s=trigger, params=dict(params)))
    return tuple(out)


def _route(ctx: _Ctx, entry: dict, default_profile: str) -> tuple[RouteSpec, RouteStats | None]:
    _keys(ctx, None, entry, _ROUTE_KEYS, _ROUTE_REQUIRED)
    town = entry["town"]
    if not isinstance(town, str) or not TOWN_PATTERN.fullmatch(town):
        raise ctx.fail("town", f"{town!r} is not a town name (town01 ... town10)")
    seed = entry["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ctx.fail("seed", f"{seed!r} is not an integer >= 0")
    profile = _choice(ctx, "profile", entry.get("profile", default_profile), PROFILE_NAMES)
    stats = None
    if "stats" in entry:
        s = _keys(ctx, "stats", entry["stats"], _STATS_KEYS, ())
        n = s.get("intersections", 0)
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise ctx.fail("stats.intersections", f"{n!r} is not an integer >= 0")
        kp = s.get("keypoint_length_m")
        stats = RouteStats(_number(ctx, "stats.length_m", s.get("length_m"), lo=0.0), n,
                           None if kp is None else _number(ctx, "stats.keypoint_length_m", kp,
                                                           lo=0.0))
    spec = RouteSpec(
        route_id=ctx.route_id or "",
        town=town,
        keypoints=_keypoints(ctx, entry["keypoints"]),
        weather=_choice(ctx, "weather", entry["weather"], ALL_WEATHERS),
        daytime=_choice(ctx, "daytime", entry["daytime"], DAYTIMES),
        traffic_density=_number(ctx, "traffic_density", entry["traffic_density"], 0.0, 1.0),
        pedestrian_density=_number(ctx, "pedestrian_density", entry["pedestrian_density"],
                                   0.0, 1.0),
        scenarios=_scenarios(ctx, entry.get("scenarios", [])),
        profile=profile,
        seed=seed,
    )
    return spec, stats


def parse_suite(data: Any, source: str = "<suite>") -> Suite:
    """Validate a decoded suite document and build its :class:`Suite`.

    Args:
        data: the decoded JSON document.
        source: a name for error messages (usually the file name).

    Raises:
        SuiteError: the document breaks the schema (one-line message).
    """
    ctx = _Ctx(source)
    _keys(ctx, None, data, _TOP_KEYS, ("version", "suite", "default_profile", "routes"))
    if data["version"] != SCHEMA_VERSION:
        raise ctx.fail("version", f"{data['version']!r} is not supported (expected "
                                  f"{SCHEMA_VERSION})")
    name = data["suite"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise ctx.fail("suite", f"{name!r} is not a suite name (letters, digits, -_.)")
    default_profile = _choice(ctx, "default_profile", data["default_profile"], PROFILE_NAMES)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ctx.fail("description", "must be a string")
    entries = data["routes"]
    if not isinstance(entries, list) or not entries:
        raise ctx.fail("routes", "must be a non-empty list")
    routes, stats, seen = [], {}, set()
    for i, entry in enumerate(entries):
        rid = entry.get("route_id") if isinstance(entry, dict) else None
        if not isinstance(rid, str) or not rid:
            raise _Ctx(source, f"#{i}").fail("route_id", f"{rid!r} is not a non-empty string")
        if rid in seen:
            raise _Ctx(source, rid).fail("route_id", "is duplicated")
        seen.add(rid)
        spec, st = _route(_Ctx(source, rid), entry, default_profile)
        routes.append(spec)
        if st is not None:
            stats[rid] = st
    return Suite(name, SCHEMA_VERSION, default_profile, description, tuple(routes), stats,
                 source)


def load_suite_file(path: str | Path) -> Suite:
    """Read and validate the suite file at ``path``.

    Raises:
        SuiteError: the file is missing, unreadable, not JSON, or breaks the schema.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise SuiteError(f"{p}: cannot read route file ({e.strerror or e})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise SuiteError(f"{p}: not valid JSON (line {e.lineno}, column {e.colno}: "
                         f"{e.msg})") from None
    return parse_suite(data, str(p))
