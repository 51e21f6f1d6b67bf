"""Where a tick's time goes: cProfile of one route with a privileged agent, in-process.

    .venv/bin/python benchmarks/profile_route.py --suite longest6-like --route 0 --game-s 60

Drives ``--game-s`` simulated seconds of one route (no sensors for the expert) under
``cProfile`` and prints the functions with the largest cumulative time, plus the ticks and
the vehicles per tick. The route ends as ``Simulation crashed`` at the cut: that is the
safety stop, not a fault.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode  # noqa: E402
from routes import load_suite  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    """Profile and print."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="longest6-like")
    p.add_argument("--route", type=int, default=0, help="route index in the suite")
    p.add_argument("--agent", default="expert")
    p.add_argument("--game-s", type=float, default=60.0)
    p.add_argument("--top", type=int, default=30)
    p.add_argument("--sort", default="cumulative", choices=("cumulative", "tottime"),
                   help="order of the printed functions")
    args = p.parse_args(argv)
    route = load_suite(args.suite).routes[args.route]
    prof = cProfile.Profile()
    start = time.perf_counter()
    prof.enable()
    res = run_episode(EpisodeTask(0, 0, route),
                      EpisodeConfig(agent=args.agent, max_game_s=args.game_s))
    prof.disable()
    wall = time.perf_counter() - start
    print(f"{args.suite} route {route.route_id} ({route.town}), {args.agent}: "
          f"{res.duration_game_s:.1f} game s in {wall:.1f} wall s")
    pstats.Stats(prof).sort_stats(args.sort).print_stats(args.top)
    return 0


if __name__ == "__main__":
    sys.exit(main())
