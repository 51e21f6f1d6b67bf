"""What the portable kernels cost: the same records driven with ``--kernels native`` and
``--kernels portable`` (``harness.runner.kernels``).

A kernel mode holds for the life of a process, so every round of each mode runs in a fresh
subprocess of this script, which drives the suite's ``--routes`` (one record each,
repetition 0, cut at ``--game-s``) through ``harness.runner.pool.run_tasks`` as ``ib-eval``
does. The modes run in turn, their order reversed every other round (A B, B A, ...), so that
the machine's drift hits both alike. Prints, per mode, the medians over rounds of the
records' system time per game second and of their mean ``run_step`` time, the ratio to
native, and whether each mode's records repeat over its rounds (they must: each mode is
deterministic on one machine). The two modes' records differ from each other by design.
Writes the table between its markers in docs/performance.md (``--no-write`` to skip).

    .venv/bin/python benchmarks/kernel_modes.py --suite longest6-like --routes 0 \\
        --game-s 60 --rounds 3
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_section import add_record_args, command_line, publish, record_end, record_routes  # noqa: E402

from harness.runner.episode import EpisodeConfig, EpisodeTask  # noqa: E402
from harness.runner.kernels import KernelMode, select_kernels  # noqa: E402
from harness.runner.pool import PoolConfig, run_tasks  # noqa: E402
from metrics.io.leaderboard_json import result_to_json  # noqa: E402
from metrics.records import RouteResult  # noqa: E402
from routes import load_suite  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- kernel_modes:begin -->", "<!-- kernel_modes:end -->"
MODES = (KernelMode.NATIVE, KernelMode.PORTABLE)


def one_round(args: argparse.Namespace) -> dict:
    """In this (fresh) process: choose ``args.one_round``'s kernels and drive the records.
    Returns the sums of game and system s, the records' mean ``run_step`` s (per call) and
    the records without their wall times, as JSON-safe values."""
    mode = KernelMode(args.one_round)
    select_kernels(mode)
    routes = load_suite(args.suite).routes
    tasks = [EpisodeTask(i, 0, routes[i]) for i in args.routes]
    config = EpisodeConfig(agent=args.agent, agent_config=args.agent_config,
                           max_game_s=args.game_s, kernels=mode)
    got: list[RouteResult] = []
    run_tasks(tasks, config, PoolConfig(workers=args.workers), lambda _t, r: got.append(r))
    got.sort(key=lambda r: r.route_id)
    game = sum(r.duration_game_s for r in got)
    steps = [r.extras.get("wall_agent_step_s", {}) for r in got]
    calls = sum(s.get("calls", 0) for s in steps)
    return {"game_s": game, "system_s": sum(r.duration_system_s for r in got),
            "step_s": sum(s.get("mean", 0.0) * s.get("calls", 0) for s in steps) / max(calls, 1),
            "ends": [record_end(r.status, r.duration_game_s, args.game_s) for r in got],
            "records": [json.dumps(result_to_json(r.reproducible_part()), sort_keys=True)
                        for r in got]}


def run_mode(mode: KernelMode, argv: list[str]) -> dict:
    """One round of ``mode`` in a subprocess of this script."""
    out = subprocess.run([sys.executable, __file__, *argv, "--one-round", mode.value],
                         capture_output=True, text=True)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise SystemExit(f"kernel_modes: the {mode.value} round failed: {last}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rounds: dict[KernelMode, list[dict]]) -> list[str]:
    """Markdown rows, one per mode: medians over rounds, and the ratio to native."""
    out = ["| kernels | record system ms per game s | mean run_step ms | system / native "
           "| records repeat over rounds |", "|---|---:|---:|---:|---|"]
    per = {m: statistics.median(1e3 * r["system_s"] / r["game_s"] for r in rounds[m])
           for m in MODES}
    for m in MODES:
        step = statistics.median(1e3 * r["step_s"] for r in rounds[m])
        repeat = all(r["records"] == rounds[m][0]["records"] for r in rounds[m])
        out.append(f"| {m.value} | {per[m]:.1f} | {step:.1f} | "
                   f"{per[m] / per[KernelMode.NATIVE]:.2f} | {'yes' if repeat else 'NO'} |")
    return out


def main(argv: list[str] | None = None) -> int:
    """Run both modes ``--rounds`` times, print and record the medians."""
    argv = list(sys.argv[1:] if argv is None else argv)
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_record_args(p, DOC, routes=[0], workers=1, game_s=60.0)
    p.add_argument("--one-round", choices=[m.value for m in MODES], help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    routes = record_routes(p, args)
    if args.one_round:
        print(json.dumps(one_round(args)))
        return 0
    rounds: dict[KernelMode, list[dict]] = {m: [] for m in MODES}
    for k in range(args.rounds):
        for m in MODES if k % 2 == 0 else MODES[::-1]:
            r = run_mode(m, argv)
            rounds[m].append(r)
            print(f"round {k + 1} {m.value}: {r['system_s']:.1f} s for {r['game_s']:.1f} "
                  f"game s", flush=True)
    repeat = all(r["records"] == rounds[m][0]["records"] for m in MODES for r in rounds[m])
    ends = sorted({e for m in MODES for r in rounds[m] for e in r["ends"]})
    cmd = command_line("kernel_modes.py", argv)
    lines = [
        f"Command: {cmd} ({args.suite} routes {', '.join(routes[i].route_id for i in args.routes)}"
        f", agent `{args.agent}`, {args.workers} worker(s), {args.rounds} round(s) of each "
        f"mode in turn, each in a fresh process, medians; records: {', '.join(ends)}; machine "
        f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores).",
        "",
        *table(rounds),
    ]
    publish("\n".join(lines), args.out, BEGIN, END, "Kernel modes", not args.no_write)
    return 0 if repeat else 1


if __name__ == "__main__":
    sys.exit(main())
