"""Where a closed-loop tick's wall time goes, per game second, without a profiler.

Drives ``--game-s`` simulated seconds of one route in-process, as ``ib-eval`` drives a record
(``harness.runner.episode.run_episode``), ``--rounds`` times for each of ``--agent-configs``
in turn (the median of each part is printed), with timers around the parts of the loop: the
sensors (``_sense``: camera rasterising, camera shading, LiDAR
sweeps, the rest), the agent (``_act``; for the InteractionNet agents also the model's input,
its forward pass and the controller) and the tick (``_tick``: ``World.step``, then the criteria
and the records). The timers are plain ``perf_counter`` pairs, put on the classes for the run
and taken off after it, so unlike ``benchmarks/profile_route.py`` (cProfile) the split is what
the code costs. Prints ms of wall time per game second for each part, one column per config,
against the 60-minute goal's budget (docs/performance.md: 87 ms per game second per worker),
and writes the table between its markers (``--no-write`` to skip). One core (OMP/MKL threads
1), as each ``ib-eval`` worker runs. A route still running at ``--game-s`` ends by the
runner's safety stop, which the printed note names as the cut, not as a crash.

    .venv/bin/python benchmarks/tick_split.py --suite longest6-like --route 0 --game-s 60 \
        --agent-configs default agents/interactionnet/configs/model-5hz.json
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import contextlib  # noqa: E402
import importlib  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections import Counter, defaultdict  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_section import command_line, publish, record_end  # noqa: E402

from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode  # noqa: E402
from routes import load_suite  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- tick_split:begin -->", "<!-- tick_split:end -->"
BUDGET_MS = 87.0
"""Wall ms per game second per worker that the 60-minute goal leaves (performance.md)."""

# (label, module, attribute path, parent label): each timer, and the row it is a part of
PARTS = (
    ("sensors", "harness.runner.episode", "_Episode._sense", None),
    ("cameras: rasterise", "harness.sensors.camera", "CameraModel.rasterize", "sensors"),
    ("cameras: shading", "harness.sensors.rig", "render_rgb", "sensors"),
    ("LiDAR sweep", "harness.sensors.lidar", "LidarModel.sweep", "sensors"),
    ("agent run_step", "harness.runner.episode", "_Episode._act", None),
    ("model input", "agents.interactionnet.agent", "InteractionNetAgent._model_input",
     "agent run_step"),
    ("model forward", "agents.interactionnet.model", "InteractionNet.forward", "agent run_step"),
    ("controller", "agents.interactionnet.controller", "CollisionAwareController.step",
     "agent run_step"),
    ("tick", "harness.runner.episode", "_Episode._tick", None),
    ("World.step", "harness.world.world", "World.step", "tick"),
)
SETUP = (
    ("run", "harness.runner.episode", "_Episode.run", None),
    ("world set-up", "harness.runner.episode", "_Episode._start_world", None),
    ("agent set-up", "harness.runner.episode", "_Episode._start_agent", None),
)
"""Timers that are not per game second: the whole record, and its set-up."""


@contextlib.contextmanager
def timers(total: dict[str, float], calls: Counter) -> Iterator[None]:
    """Put a timer on every part of :data:`PARTS` for the block; restore them after."""
    restore = []
    try:
        for label, module, path, _ in PARTS + SETUP:
            *owner_path, name = path.split(".")
            owner = importlib.import_module(module)
            for part in owner_path:
                owner = getattr(owner, part)
            inner = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)
            restore.append((owner, name, inner))

            def timed(*args, _inner=inner, _label=label, **kwargs):  # type: ignore[no-untyped-def]
                t0 = time.perf_counter()
                try:
                    return _inner(*args, **kwargs)
                finally:
                    total[_label] += time.perf_counter() - t0
                    calls[_label] += 1

            setattr(owner, name, timed)
        yield
    finally:
        for owner, name, inner in reversed(restore):
            setattr(owner, name, inner)


def split_rows(total: dict[str, float], calls: Counter, game_s: float, loop_s: float
               ) -> list[tuple[str, float, int]]:
    """(label, ms per game s, calls) rows in :data:`PARTS` order, each parent followed by
    its parts and an "other" row for what its parts leave; then "runner loop, other"."""
    rows: list[tuple[str, float, int]] = []
    per = 1e3 / game_s
    for label, _, _, parent in PARTS:
        if parent is not None:
            continue
        rows.append((label, total[label] * per, calls[label]))
        kids = [k for k, _, _, p in PARTS if p == label and calls[k]]
        for k in kids:
            rows.append(("  " + k, total[k] * per, calls[k]))
        if kids:
            rows.append((f"  {label}, other", (total[label] - sum(total[k] for k in kids)) * per,
                         0))
    top = sum(total[k] for k, _, _, p in PARTS if p is None)
    rows.append(("runner loop, other", (loop_s - top) * per, 0))
    return rows


def drive(route, agent: str, agent_config: str | None, game_s: float
          ) -> tuple[list[tuple[str, float, int]], object]:
    """One record with the timers on: (its split rows, set-up not counted; its RouteResult)."""
    total: dict[str, float] = defaultdict(float)
    calls: Counter = Counter()
    with timers(total, calls):
        res = run_episode(EpisodeTask(0, 0, route), EpisodeConfig(
            agent=agent, agent_config=agent_config, max_game_s=game_s))
    if res.duration_game_s <= 0 or not calls["tick"]:
        raise SystemExit(f"tick_split: the record drove no tick ({res.status.value}); "
                         "nothing to split")
    setup = total["world set-up"] + total["agent set-up"]
    return split_rows(total, calls, res.duration_game_s, total["run"] - setup), res


def median_rows(rounds: list[list[tuple[str, float, int]]]) -> list[tuple[str, float, int]]:
    """Per label, the median ms per game s over rounds of one config (calls from the first)."""
    rows = []
    for label, _, n in rounds[0]:
        values = [ms for r in rounds for lab, ms, _ in r if lab == label]
        rows.append((label, statistics.median(values), n))
    return rows


def table(names: list[str], splits: list[list[tuple[str, float, int]]]) -> list[str]:
    """Markdown rows: a part per row, a column (ms per game s, calls) per agent config."""
    head = "| part | " + " | ".join(f"`{n}`: ms per game s (calls)" for n in names) + " |"
    out = [head, "|---|" + "---:|" * len(names)]
    labels = list(dict.fromkeys(label for rows in splits for label, _, _ in rows))
    by_label = [{label: (ms, n) for label, ms, n in rows} for rows in splits]
    for label in labels:
        name = label.strip() if not label.startswith(" ") else "&nbsp;&nbsp;" + label.strip()
        cells = []
        for rows in by_label:
            ms, n = rows.get(label, (None, 0))
            cells.append("" if ms is None else f"{ms:.1f}" + (f" ({n})" if n else ""))
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    loops = [sum(ms for label, ms, _ in rows if not label.startswith(" ")) for rows in splits]
    out.append("| **loop, all** | " + " | ".join(f"**{v:.1f}**" for v in loops) + " |")
    out.append(f"| loop / the {BUDGET_MS:.0f} ms budget | "
               + " | ".join(f"{v / BUDGET_MS:.2f}" for v in loops) + " |")
    out.append("| real time, one core | " + " | ".join(f"{1e3 / v:.2f}x" for v in loops) + " |")
    return out


def main(argv: list[str] | None = None) -> int:
    """Drive the route ``--rounds`` times per agent config with the timers on, print and
    record the medians."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="longest6-like")
    p.add_argument("--route", type=int, default=0, help="route index in the suite")
    p.add_argument("--agent", default="interactionnet")
    p.add_argument("--agent-configs", nargs="+", default=["default"],
                   help="as ib-eval's --agent-config, one record each; 'default' for none")
    p.add_argument("--game-s", type=float, default=60.0)
    p.add_argument("--rounds", type=int, default=1,
                   help="drive every config this many times, in turn; medians are printed")
    p.add_argument("--out", type=Path, default=DOC, help="docs file to write the section to")
    p.add_argument("--no-write", action="store_true")
    args = p.parse_args(argv)
    routes = load_suite(args.suite).routes
    if not 0 <= args.route < len(routes) or args.game_s <= 0 or args.rounds < 1:
        p.error(f"--route must be in 0..{len(routes) - 1}, --game-s > 0 and --rounds >= 1")
    route = routes[args.route]
    names = [Path(c).stem if c != "default" else "default" for c in args.agent_configs]
    runs: list[list[list[tuple[str, float, int]]]] = [[] for _ in names]
    notes = {}
    for _ in range(args.rounds):  # A B C, A B C, ...: machine drift hits every config alike
        for k, conf in enumerate(args.agent_configs):
            rows, res = drive(route, args.agent, None if conf == "default" else conf,
                              args.game_s)
            runs[k].append(rows)
            end = record_end(res.status, res.duration_game_s, args.game_s)
            notes[names[k]] = f"`{names[k]}` {res.duration_game_s:.1f} game s, {end}"
    splits = [median_rows(r) for r in runs]
    cmd = command_line("tick_split.py", argv)
    lines = [
        f"Command: {cmd} ({args.suite} route {route.route_id}, {route.town}, agent "
        f"`{args.agent}`, {args.rounds} record(s) per config driven in turn on one core, the "
        f"median of each part over them: {'; '.join(notes.values())}; set-up not counted; "
        f"machine load average {os.getloadavg()[0]:.1f} on 2 cores).",
        "",
        *table(names, splits),
    ]
    body = "\n".join(lines)
    publish(body, args.out, BEGIN, END, "Closed-loop tick split", not args.no_write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
