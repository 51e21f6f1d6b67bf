"""What the workers' thread cap is worth: the same records run by ``--workers N`` with each
worker's native pools left at the libraries' defaults and capped at 1 thread.

Runs the suite's ``--routes`` (one record each, repetition 0, cut at ``--game-s``) through
``harness.runner.pool.run_tasks`` as ``ib-eval`` runs them, once per variant per round, the
variants in turn and their order reversed every other round (A B, B A, ...), so that the
machine's drift hits both alike. Prints, per variant, the median over rounds of the pool's
wall time (forking, set-up and driving), the records' own system time per game second, and
the game seconds played per wall second; and whether the two variants' records are the same
(they must be: the cap changes no result). A record still running at ``--game-s`` ends by the
runner's safety stop, which the printed note names as the cut, not as a crash. Writes the
table between its markers in docs/performance.md (``--no-write`` to skip).

    .venv/bin/python benchmarks/worker_threads.py --suite longest6-like --routes 0 1 \\
        --workers 2 --game-s 120 --rounds 3
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_section import add_record_args, command_line, publish, record_end, record_routes  # noqa: E402

from harness.runner.episode import EpisodeConfig, EpisodeTask  # noqa: E402
from harness.runner.pool import PoolConfig, run_tasks  # noqa: E402
from metrics.records import RouteResult  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- worker_threads:begin -->", "<!-- worker_threads:end -->"
VARIANTS = (("library defaults", None), ("capped at 1", 1))


@dataclasses.dataclass(frozen=True)
class Round:
    """One pool run: wall s of ``run_tasks``, the records' game s and system s (sums)."""

    wall_s: float
    game_s: float
    system_s: float
    records: tuple[RouteResult, ...]


def run_round(tasks: list[EpisodeTask], config: EpisodeConfig, workers: int,
              threads: int | None) -> Round:
    """Run ``tasks`` once over ``workers`` workers with the given native thread cap."""
    got: list[RouteResult] = []
    t0 = time.perf_counter()
    run_tasks(tasks, config, PoolConfig(workers=workers, native_threads=threads),
              lambda _t, r: got.append(r))
    wall = time.perf_counter() - t0
    got.sort(key=lambda r: r.route_id)
    return Round(wall, sum(r.duration_game_s for r in got),
                 sum(r.duration_system_s for r in got), tuple(got))


def comparable(r: RouteResult) -> RouteResult:
    """The record without its wall times (the only fields the variants may differ in)."""
    return r.reproducible_part()


def table(rounds: list[list[Round]]) -> list[str]:
    """Markdown rows, one per variant: medians over rounds, and the ratio to the first."""
    out = ["| worker pools | pool wall s | record system ms per game s | game s per wall s "
           "| wall / library defaults |", "|---|---:|---:|---:|---:|"]
    base = statistics.median(r.wall_s for r in rounds[0])
    for (name, _), runs in zip(VARIANTS, rounds):
        wall = statistics.median(r.wall_s for r in runs)
        per = statistics.median(1e3 * r.system_s / r.game_s for r in runs)
        rate = statistics.median(r.game_s / r.wall_s for r in runs)
        out.append(f"| {name} | {wall:.1f} | {per:.1f} | {rate:.2f} | {wall / base:.2f} |")
    return out


def main(argv: list[str] | None = None) -> int:
    """Run both variants ``--rounds`` times, print and record the medians."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_args(p, DOC, routes=[0, 1], workers=2, game_s=120.0)
    args = p.parse_args(argv)
    routes = record_routes(p, args)
    tasks = [EpisodeTask(i, 0, routes[i]) for i in args.routes]
    config = EpisodeConfig(agent=args.agent, agent_config=args.agent_config,
                           max_game_s=args.game_s)
    rounds: list[list[Round]] = [[] for _ in VARIANTS]
    for k in range(args.rounds):
        order = range(len(VARIANTS)) if k % 2 == 0 else reversed(range(len(VARIANTS)))
        for v in order:
            rounds[v].append(run_round(tasks, config, args.workers, VARIANTS[v][1]))
            r = rounds[v][-1]
            print(f"round {k + 1} {VARIANTS[v][0]}: {r.wall_s:.1f} s wall, "
                  f"{r.game_s:.1f} game s", flush=True)
    same = all([comparable(r) for r in a.records] == [comparable(r) for r in b.records]
               for a, b in zip(rounds[0], rounds[1]))
    statuses = sorted({record_end(r.status, r.duration_game_s, args.game_s)
                       for runs in rounds for x in runs for r in x.records})
    cmd = command_line("worker_threads.py", argv)
    lines = [
        f"Command: {cmd} ({args.suite} routes {', '.join(routes[i].route_id for i in args.routes)}"
        f", agent `{args.agent}`, {args.workers} worker(s), {args.rounds} round(s) of each "
        f"variant in turn, medians; records: {', '.join(statuses)}; the two variants' records "
        f"{'are the same' if same else 'DIFFER'}; machine load average "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores).",
        "",
        *table(rounds),
    ]
    body = "\n".join(lines)
    publish(body, args.out, BEGIN, END, "Worker thread pools", not args.no_write)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
