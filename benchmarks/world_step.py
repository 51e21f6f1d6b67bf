"""World-step benchmark: step cost vs highway-env, and background crash rate.

1. Median wall time of one ``World.step`` (one core) with 25, 50, 100 and 200 background
   vehicles near the ego, next to highway-env's own ``highway-v0`` step
   (``road.act()`` + ``road.step(dt)``) with the same vehicle count, in the same run.
2. Background collisions per 100 vehicle-km over dense traffic (traffic and pedestrian
   density 1: a car at every spawn point of the active area) in three towns, classified
   (car-car or car-pedestrian, in a junction or on a lane, red-light runner or not).

The ego stays parked at the free curb spot nearest the town centre, braking, so it
never blocks traffic. Prints a table and rewrites its own section of ``docs/performance.md``
(between ``<!-- world_step:begin -->`` and ``<!-- world_step:end -->``).

    python benchmarks/world_step.py            # full run
    python benchmarks/world_step.py --quick    # smoke: seconds, small counts
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")  # one core (set before numpy is imported)

import argparse  # noqa: E402
import collections  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_section import write_section as _write_section  # noqa: E402

from harness.world.config import DEFAULT  # noqa: E402
from harness.world.control import VehicleControl  # noqa: E402
from harness.world.towns import get_town  # noqa: E402
from harness.world.world import World  # noqa: E402
from routes.spec import RouteSpec  # noqa: E402

BEGIN, END = "<!-- world_step:begin -->", "<!-- world_step:end -->"
STEP_TOWN = "town08"
CRASH_TOWNS = ("town03", "town04", "town10")
BRAKE = VehicleControl(brake=1.0)


def _parked_world(town: str, config, density: float, seed: int,
                  pedestrians: float = 0.0) -> World:
    """A world of ``town`` whose ego is parked at the free curb spot nearest the centre."""
    m = get_town(town)
    sp = np.asarray(m.spawn_points)
    x0, y0, x1, y1 = m.layers.bounds
    c = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    k = int(np.argmin(np.hypot(sp[:, 0] - c[0], sp[:, 1] - c[1])))
    q = m.lane_at(sp[k, :2], float(sp[k, 2]))
    end = m.lane(q.lane_index).position(min(q.s + 5.0, m.lane(q.lane_index).length), 0.0)
    route = RouteSpec("bench", town, ((float(sp[k, 0]), float(sp[k, 1])),
                                      (float(end[0]), float(end[1]))),
                      traffic_density=density, pedestrian_density=pedestrians, seed=seed)
    world = World(config)
    world.reset(route, seed)
    pk = np.asarray(m.parking_spots)
    cars = world.traffic.parked
    taken = np.array([np.min(np.hypot(cars.x - x, cars.y - y)) < 1.0 if len(cars.x) else False
                      for x, y, _ in pk])
    d = np.hypot(pk[:, 0] - c[0], pk[:, 1] - c[1]) + np.where(taken, 1e9, 0.0)
    j = int(np.argmin(d))  # the nearest free curb spot
    world.ego.x, world.ego.y, world.ego.yaw = (float(v) for v in pk[j])
    world.traffic.remove({v.id for v in world.traffic.vehicles})
    world.traffic.top_up(world.ego.position, density, 0.0)
    return world


def world_step_ms(n: int, warmup: int, ticks: int) -> tuple[float, int]:
    """(median ms per World.step, vehicles present) with ``n`` background cars."""
    cfg = replace(DEFAULT, active_radius=420.0, max_vehicles=n, pedestrian_density=0.0)
    world = _parked_world(STEP_TOWN, cfg, 1.0, 0)
    for _ in range(warmup):
        world.step(BRAKE)
    times = []
    for _ in range(ticks):
        t0 = time.perf_counter()
        world.step(BRAKE)
        times.append(time.perf_counter() - t0)
    return 1000.0 * float(np.median(times)), len(world.traffic.vehicles)


def highway_step_ms(n: int, warmup: int, ticks: int) -> float:
    """Median ms of highway-v0's ``road.act(); road.step(dt)`` with ``n`` other cars."""
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers highway-v0)

    env = gym.make("highway-v0", config={"vehicles_count": n, "lanes_count": 4})
    env.reset(seed=0)
    road = env.unwrapped.road
    dt = 1.0 / env.unwrapped.config["simulation_frequency"]
    for _ in range(warmup):
        road.act()
        road.step(dt)
    times = []
    for _ in range(ticks):
        t0 = time.perf_counter()
        road.act()
        road.step(dt)
        times.append(time.perf_counter() - t0)
    env.close()
    return 1000.0 * float(np.median(times))


def crash_rate(town: str, minutes: float, seed: int) -> dict:
    """Dense traffic for ``minutes`` of simulated time; crash counts and vehicle-km."""
    world = _parked_world(town, DEFAULT, 1.0, seed, pedestrians=1.0)
    t0 = time.perf_counter()
    for _ in range(int(round(minutes * 60.0 / DEFAULT.dt))):
        world.step(BRAKE)
    crashes = world.traffic.crashes
    kinds = collections.Counter(
        ("pedestrian" if c.other_is_pedestrian else "vehicle",
         "junction" if c.junction_id is not None else "lane") for c in crashes)
    return {"town": town, "minutes": minutes, "km": world.traffic.vehicle_km,
            "crashes": len(crashes), "red": sum(c.red_light_runner for c in crashes),
            "kinds": dict(kinds), "cars": len(world.traffic.vehicles),
            "wall_s": time.perf_counter() - t0}


def _markdown(command: str, steps: list, crashes: list) -> str:
    lines = [f"Command: `{command}`", "",
             f"Machine: {platform.machine()}, Python {platform.python_version()}, "
             f"one thread (OMP/MKL = 1). World step: {STEP_TOWN}, ego parked, no pedestrians; "
             "highway-v0: 4 lanes, `road.act()` + `road.step(dt)`.", "",
             "| vehicles | World.step median ms | highway-v0 step median ms "
             "| ratio (ours / highway) |", "|---:|---:|---:|---:|"]
    for n, have, ours, hw in steps:
        lines.append(f"| {n} ({have} present) | {ours:.2f} | {hw:.2f} | {ours / hw:.2f} |")
    km = sum(c["km"] for c in crashes)
    total = sum(c["crashes"] for c in crashes)
    minutes = sum(c["minutes"] for c in crashes)
    lines += ["", f"Background collisions, dense traffic and pedestrians (density 1), "
              f"{minutes:g} simulated minutes in total. A collision is a new contact between "
              "two background actors (car-car or car-pedestrian); vehicle-km counts background "
              "cars only; the ego is parked.", "",
              "| town | sim min | cars at end | vehicle-km | collisions | per 100 vehicle-km |"
              " red-light runner involved | kinds |", "|---|---:|---:|---:|---:|---:|---:|---|"]
    for c in crashes:
        rate = 100.0 * c["crashes"] / max(c["km"], 1e-9)
        kinds = ", ".join(f"{a}/{b}: {k}" for (a, b), k in sorted(c["kinds"].items())) or "-"
        lines.append(f"| {c['town']} | {c['minutes']:g} | {c['cars']} | {c['km']:.1f} | "
                     f"{c['crashes']} | {rate:.2f} | {c['red']} | {kinds} |")
    lines.append(f"| all | {minutes:g} | | {km:.1f} | {total} | "
                 f"{100.0 * total / max(km, 1e-9):.2f} | {sum(c['red'] for c in crashes)} | |")
    return "\n".join(lines)


def write_section(path: Path, body: str) -> None:
    """Replace the text between the markers in ``path`` (appending them if missing)."""
    _write_section(path, BEGIN, END, "World step", body)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; returns the exit code."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run (small, seconds)")
    ap.add_argument("--minutes", type=float, default=20.0,
                    help="simulated minutes of dense traffic per town (default 20)")
    ap.add_argument("--out", type=Path, default=Path("docs/performance.md"),
                    help="markdown file whose world_step section is rewritten")
    args = ap.parse_args(argv)
    counts = (25, 50) if args.quick else (25, 50, 100, 200)
    warmup, ticks = (10, 20) if args.quick else (100, 300)
    towns = CRASH_TOWNS[:1] if args.quick else CRASH_TOWNS
    minutes = 0.25 if args.quick else args.minutes
    steps = []
    for n in counts:
        ours, have = world_step_ms(n, warmup, ticks)
        hw = highway_step_ms(n, min(warmup, 20), max(20, min(ticks, 6000 // n)))  # O(N^2)
        steps.append((n, have, ours, hw))
        print(f"{n:4d} vehicles ({have} present): world {ours:7.2f} ms   highway-v0 "
              f"{hw:7.2f} ms   ratio {ours / hw:5.2f}", flush=True)
    crashes = []
    for i, town in enumerate(towns):
        c = crash_rate(town, minutes, seed=i)
        crashes.append(c)
        print(f"{town}: {c['minutes']:g} min, {c['km']:.1f} vehicle-km, {c['crashes']} "
              f"collisions ({c['red']} with a red-light runner) {c['kinds']}, "
              f"{c['wall_s']:.0f} s wall", flush=True)
    command = "python benchmarks/world_step.py" + (" --quick" if args.quick else "") + (
        f" --minutes {args.minutes:g}" if not args.quick and args.minutes != 20.0 else "")
    write_section(args.out, _markdown(command, steps, crashes))
    print(f"wrote the world_step section of {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
