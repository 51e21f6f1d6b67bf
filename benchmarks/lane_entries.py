"""What the world versions' per-tick extras cost: ``World._ego_entries`` (where the ego is
registered for the cars' leader search; v3's oriented lane entries) in every version and,
in v4, the stuck-car clocks (``IdleRemoval.update``), next to a whole ``World.step`` with the
route's traffic, in one process on one core.

    python benchmarks/lane_entries.py [--route 21] [--ticks 400]

Each version drives ``longest6-like`` route ``--route`` with the same seed and a fixed
throttle for ``--ticks`` ticks (so the scenes differ only by the versions' behaviour); then
the best of 7 rounds of 2,000 ``_ego_entries`` calls (and ``IdleRemoval.update`` calls) on
the last scene, and the mean step time of the ticks after the first 100.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402

from harness.world.config import WORLD_VERSIONS  # noqa: E402
from harness.world.control import VehicleControl  # noqa: E402
from harness.world.idle_removal import at_light  # noqa: E402
from harness.world.world import World  # noqa: E402
from routes import load_suite  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--route", type=int, default=21)
    ap.add_argument("--ticks", type=int, default=400)
    args = ap.parse_args()
    route = load_suite("longest6-like").routes[args.route]
    print(f"route {route.route_id} ({route.town}), {args.ticks} ticks")
    for name, cfg in WORLD_VERSIONS.items():
        world = World(cfg)
        world.reset(route, route.seed)
        steps = []
        for k in range(args.ticks):
            t = time.perf_counter()
            world.step(VehicleControl(throttle=0.3))
            if k >= 100:
                steps.append(time.perf_counter() - t)
        best = _best(world._ego_entries)
        step = sum(steps) / len(steps)
        print(f"{name}: _ego_entries {best * 1e6:7.1f} us, World.step {step * 1e3:6.2f} ms "
              f"({len(world.traffic.vehicles)} cars; entries = {100 * best / step:.1f}% "
              "of a step)")
        if (removal := world.traffic.idle_removal) is not None:
            traffic = world.traffic
            clocks = _best(partial(removal.update, world.t, traffic.vehicles,
                                   partial(at_light, traffic.graph)))
            print(f"{name}: IdleRemoval.update {clocks * 1e6:7.1f} us "
                  f"({100 * clocks / step:.1f}% of a step)")


def _best(call, n: int = 2000, rounds: int = 7) -> float:
    """The best of ``rounds`` rounds of ``n`` calls, s per call."""
    best = float("inf")
    for _ in range(rounds):
        t = time.perf_counter()
        for _ in range(n):
            call()
        best = min(best, (time.perf_counter() - t) / n)
    return best


if __name__ == "__main__":
    main()
