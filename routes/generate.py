"""Rebuild every suite file from seeds: ``python -m routes.generate``.

Each suite is a :class:`Recipe`; routes are random walks on the real towns' lane graphs
(:mod:`routes.walk`), so every route is drivable, and the output is byte-for-byte the
same on every run (seeded ``numpy`` generators, fixed rounding, fixed key order).

    python -m routes.generate                 # writes routes/suites/*.json
    python -m routes.generate --check         # exit 1 if a shipped file differs
    python -m routes.generate --suite smoke --out /tmp/suites
    python -m routes.generate --with-town05 --suite training   # + training-with-town05
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from routes.load import SCHEMA_VERSION, parse_suite
from routes.scenes import place_scenarios
from routes.spec import ALL_WEATHERS, DAYTIMES, WEATHERS
from routes.walk import TURNS, Route, passes_crosswalk, random_walk, realise

SUITES_DIR = Path(__file__).resolve().parent / "suites"
MAX_ATTEMPTS = 2000
"""Walks tried per route before giving up."""


class GenerationError(RuntimeError):
    """A recipe that cannot be met in a town (one-line message)."""


@dataclass(frozen=True)
class Recipe:
    """How one suite is made.

    Attributes:
        name, description, default_profile: the suite file's header.
        seed: the suite's root seed.
        towns: towns, in order; ``per_town`` routes each (route ids count up over towns).
        lengths_m: target dense lengths, m, cycled over a town's routes (each jittered
            by up to ``jitter`` of itself); None: the walk stops on ``junctions``.
        length_range_m: accepted dense lengths, m.
        junctions: (target, lo, hi): the walk stops ``tail_m`` after the target-th
            junction; routes passing fewer than lo or more than hi distinct junctions are
            rejected. None: any count.
        conditions: ``"longest6"`` (route k of town t: weather (k + t) mod 6, daytime k:
            each of the 36 pairs once), ``"clear-noon"``, or ``"cycle"`` (all weathers and
            daytimes in turn).
        traffic, pedestrians: (lo, hi) density ranges (uniform, rounded to 0.05).
        scenarios_per_km, scenarios_min: scenario events per route (see routes.scenes).
        features: per route in a town, what it must pass: ``"signal"``, ``"stop"``,
            ``"crosswalk"`` (a turn over a crosswalk, with a pedestrian crossing there).
        tail_m: distance driven after the last junction with ``junctions``, m.
        jitter: relative jitter of the length targets.
    """

    name: str
    description: str
    default_profile: str
    seed: int
    towns: tuple[str, ...]
    per_town: int
    lengths_m: tuple[float, ...] | None
    length_range_m: tuple[float, float]
    junctions: tuple[int, int, int] | None
    conditions: str
    traffic: tuple[float, float]
    pedestrians: tuple[float, float]
    scenarios_per_km: float
    scenarios_min: int
    features: tuple[str, ...] | None = None
    tail_m: float = 40.0
    jitter: float = 0.05


TRAINING_TOWNS = ("town01", "town02", "town03", "town04", "town06", "town07", "town08",
                  "town09", "town10")
"""Every town but the held-out ``town05`` (Town05 protocol: no training data there)."""

RECIPES: tuple[Recipe, ...] = (
    Recipe("longest6-like", "Longest6 analogue: 6 routes in each of 6 towns, 0.7-2.8 km "
           "(mean ~1.5 km), each route a unique weather x daylight pair, a vehicle at every "
           "spawn point, scenario events.", "longest6", 6, tuple(f"town0{i}" for i in range(1, 7)),
           6, (750.0, 1000.0, 1300.0, 1650.0, 1950.0, 2350.0), (700.0, 2800.0), None,
           "longest6", (1.0, 1.0), (1.0, 1.0), 3.0, 2),
    Recipe("town05-short-like", "Town05 Short analogue: 10 routes of 100-500 m with ~3 "
           "intersections in the held-out town05, clear noon, dense traffic, dense "
           "adversarial events.", "lb1", 51, ("town05",), 10, None, (100.0, 500.0),
           (3, 2, 4), "clear-noon", (1.0, 1.0), (1.0, 1.0), 6.0, 2, tail_m=30.0),
    Recipe("town05-long-like", "Town05 Long analogue: 10 routes of 1-2 km with ~10 "
           "intersections in town05, clear noon, dense traffic, dense adversarial events.",
           "lb1", 52, ("town05",), 10, None, (1000.0, 2000.0), (10, 8, 12), "clear-noon",
           (1.0, 1.0), (1.0, 1.0), 6.0, 4),
    Recipe("smoke", "CI smoke suite: 3 routes of at most 200 m in town01 passing a "
           "signalised junction, a stop sign, and a crosswalk with a crossing pedestrian; "
           "light traffic.", "lb1", 1, ("town01",), 3, (150.0, 160.0, 170.0), (100.0, 200.0),
           None, "clear-noon", (0.15, 0.15), (0.2, 0.2), 0.0, 0,
           features=("signal", "stop", "crosswalk"), jitter=0.0),
    Recipe("training", "Data-collection suite: 24 routes in each of the 9 towns other than "
           "town05, 200-1200 m, every weather and daylight, varied traffic and pedestrian "
           "density and scenario events.", "lb1", 7, TRAINING_TOWNS, 24,
           (250.0, 400.0, 550.0, 700.0, 850.0, 1000.0, 1150.0), (200.0, 1250.0), None,
           "cycle", (0.2, 1.0), (0.0, 1.0), 2.0, 0, jitter=0.08),
)


def with_town05(recipe: Recipe) -> Recipe:
    """The training recipe with town05 added (Longest6-style training)."""
    return dataclasses.replace(recipe, name=f"{recipe.name}-with-town05",
                               towns=tuple(sorted(recipe.towns + ("town05",))),
                               description=recipe.description + " With town05 added.")


def _stop_rule(recipe: Recipe, target: float):
    if recipe.junctions is not None:
        want, tail = recipe.junctions[0], recipe.tail_m
        return lambda length, n, since: n >= want and since >= tail
    return lambda length, n, since: length >= target


def _accept(recipe: Recipe, town, route: Route, feature: str | None) -> bool:
    lo, hi = recipe.length_range_m
    if not lo <= route.length_m <= hi:
        return False
    if recipe.junctions is not None:
        _, jlo, jhi = recipe.junctions
        if not jlo <= route.intersections <= jhi:
            return False
    if feature == "signal":
        return any(c.control == "signal" for c in route.crossings)
    if feature == "stop":
        return any(c.control == "stop" for c in route.crossings)
    if feature == "crosswalk":
        return any(c.command in TURNS for c in route.crossings) and passes_crosswalk(town,
                                                                                     route)
    return True


def _conditions(recipe: Recipe, t: int, k: int, n: int) -> tuple[str, str]:
    if recipe.conditions == "longest6":
        return WEATHERS[(k + t) % len(WEATHERS)], DAYTIMES[k % len(DAYTIMES)]
    if recipe.conditions == "clear-noon":
        return "Clear", "Noon"
    # n = 0 .. 41 visits every (weather, daytime) pair once, then it repeats
    return ALL_WEATHERS[n % len(ALL_WEATHERS)], DAYTIMES[(n // len(ALL_WEATHERS))
                                                         % len(DAYTIMES)]


def _density(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    lo, hi = lo_hi
    return lo if lo == hi else round(round(float(rng.uniform(lo, hi)) / 0.05) * 0.05, 2)


def _route_entry(recipe: Recipe, t: int, k: int, n: int, taken: set) -> dict[str, Any]:
    from harness.world.towns import get_town

    name = recipe.towns[t]
    town = get_town(name)
    rng = np.random.default_rng([recipe.seed, t, k])
    target = 0.0
    if recipe.lengths_m is not None:
        base = recipe.lengths_m[k % len(recipe.lengths_m)]
        target = base * (1.0 + recipe.jitter * float(rng.uniform(-1.0, 1.0)))
    feature = recipe.features[k] if recipe.features else None
    stop = _stop_rule(recipe, target)
    for _ in range(MAX_ATTEMPTS):
        walk = random_walk(town, rng, stop)
        route = realise(town, walk) if walk is not None else None
        if (route is not None and (name, walk.lanes) not in taken
                and _accept(recipe, town, route, feature)):
            taken.add((name, walk.lanes))
            break
    else:
        raise GenerationError(f"{recipe.name}: no acceptable route {n} in {name} after "
                              f"{MAX_ATTEMPTS} walks (target {target:.0f} m, {feature=})")
    weather, daytime = _conditions(recipe, t, k, n)
    count = max(recipe.scenarios_min, round(recipe.scenarios_per_km * route.length_m / 1000))
    must = ("pedestrian_in_turn",) if feature == "crosswalk" else ()
    scenarios = place_scenarios(town, route, rng, max(count, len(must)), must)
    kp_len = float(sum(np.hypot(b[0] - a[0], b[1] - a[1])
                       for a, b in zip(route.keypoints, route.keypoints[1:])))
    return {
        "route_id": str(n), "town": name, "weather": weather, "daytime": daytime,
        "traffic_density": _density(rng, recipe.traffic),
        "pedestrian_density": _density(rng, recipe.pedestrians),
        "seed": int(rng.integers(0, 2**31 - 1)),
        "stats": {"length_m": round(route.length_m, 2), "keypoint_length_m": round(kp_len, 2),
                  "intersections": route.intersections},
        "scenarios": scenarios,
        "keypoints": [list(p) for p in route.keypoints],
    }


def build(recipe: Recipe) -> dict[str, Any]:
    """The suite document of ``recipe`` (validated with the loader)."""
    routes, n, taken = [], 0, set()
    for t in range(len(recipe.towns)):
        for k in range(recipe.per_town):
            routes.append(_route_entry(recipe, t, k, n, taken))
            n += 1
    doc = {"version": SCHEMA_VERSION, "suite": recipe.name, "description": recipe.description,
           "default_profile": recipe.default_profile,
           "generator": {"module": "routes.generate", "seed": recipe.seed,
                         "towns": list(recipe.towns)},
           "routes": routes}
    parse_suite(json.loads(json.dumps(doc)), f"<generated {recipe.name}>")
    return doc


def render(doc: dict[str, Any]) -> str:
    """The file text: 2-space JSON with each route's keypoints and scenarios compact."""
    lines = ["{"]
    head = [(k, v) for k, v in doc.items() if k != "routes"]
    for key, value in head:
        lines.append(f"  {json.dumps(key)}: {json.dumps(value)},")
    lines.append('  "routes": [')
    for i, route in enumerate(doc["routes"]):
        lines.append("    {")
        items = list(route.items())
        for j, (key, value) in enumerate(items):
            if key in ("scenarios", "keypoints") and value:
                inner = ",\n".join(f"        {json.dumps(v)}" for v in value)
                text = f"[\n{inner}\n      ]"
            else:
                text = json.dumps(value)
            lines.append(f"      {json.dumps(key)}: {text}" + ("," if j < len(items) - 1 else ""))
        lines.append("    }" + ("," if i < len(doc["routes"]) - 1 else ""))
    lines += ["  ]", "}"]
    return "\n".join(lines) + "\n"


def recipe(name: str) -> Recipe:
    """The shipped recipe called ``name``."""
    for r in RECIPES:
        if r.name == name:
            return r
    raise KeyError(f"unknown suite recipe {name!r}; choose one of: "
                   + ", ".join(r.name for r in RECIPES))


def main(argv: list[str] | None = None) -> int:
    """``python -m routes.generate``: write (or ``--check``) the suite files."""
    p = argparse.ArgumentParser(prog="python -m routes.generate", description=__doc__.split(
        "\n")[0])
    p.add_argument("--suite", action="append", choices=[r.name for r in RECIPES],
                   help="only this suite (repeatable); default: all")
    p.add_argument("--out", type=Path, default=SUITES_DIR, help="output folder")
    p.add_argument("--check", action="store_true",
                   help="compare with the files in --out instead of writing; exit 1 on a "
                        "difference")
    p.add_argument("--with-town05", action="store_true",
                   help="also write training-with-town05 (training plus town05 routes)")
    args = p.parse_args(argv)
    chosen = [recipe(n) for n in args.suite] if args.suite else list(RECIPES)
    if args.with_town05:
        chosen.append(with_town05(recipe("training")))
    stale = []
    for r in chosen:
        text = render(build(r))
        path = args.out / f"{r.name}.json"
        if args.check:
            same = path.is_file() and path.read_text(encoding="utf-8") == text
            print(f"{path}: {'up to date' if same else 'DIFFERS'}")
            if not same:
                stale.append(path)
            continue
        args.out.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        print(f"{path}: {len(json.loads(text)['routes'])} routes")
    return 1 if stale else 0


if __name__ == "__main__":
    sys.exit(main())
