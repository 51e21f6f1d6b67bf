"""Helpers of the benchmarks: the command line, the docs section between markers, a record's end."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from metrics.records import RouteStatus


def write_section(path: Path, begin: str, end: str, heading: str, body: str) -> None:
    """Put ``body`` between the ``begin`` / ``end`` markers of ``path``; where they are
    missing, append a ``## heading`` section with them. Written through a temporary file,
    so an interrupted run leaves the old file."""
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    block = f"{begin}\n{body}\n{end}"
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        text = head + block + rest.split(end, 1)[1]
    else:
        text = text.rstrip("\n") + ("\n\n" if text else "") + f"## {heading}\n" + block + "\n"
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def command_line(script: str, argv: list[str] | None) -> str:
    """The command that ran ``benchmarks/<script>``, backquoted for the docs (``argv`` None:
    this process's own arguments)."""
    given = sys.argv[1:] if argv is None else argv
    return "`" + " ".join([f".venv/bin/python benchmarks/{script}", *given]) + "`"


def publish(body: str, path: Path, begin: str, end: str, heading: str, write: bool) -> None:
    """Print ``body``, and with ``write`` put it in its section of ``path``
    (:func:`write_section`)."""
    print(body)
    if write:
        write_section(path, begin, end, heading, body)


def record_end(status: RouteStatus, game_s: float, cut_s: float) -> str:
    """How a record driven up to a benchmark's cut ended, for the docs: a record still running at
    ``cut_s`` ends as ``Failed - Simulation crashed`` (the runner's safety stop,
    ``EpisodeConfig.max_game_s``), which reads as a fault, so it is named as the cut."""
    if status is RouteStatus.SIMULATION_CRASHED and game_s >= cut_s - 1e-6:
        return f"cut at {cut_s:g} game s"
    return status.value


def add_record_args(p: argparse.ArgumentParser, doc: Path, routes: list[int], workers: int,
                    game_s: float) -> None:
    """The options of a benchmark that drives a few records of a suite in rounds: the suite,
    its ``--routes`` (indices, one record each), the agent, ``--workers``, the cut at
    ``--game-s``, ``--rounds``, and the docs file (``--out``, ``--no-write``)."""
    p.add_argument("--suite", default="longest6-like")
    p.add_argument("--routes", type=int, nargs="+", default=routes,
                   help="route indices in the suite, one record each")
    p.add_argument("--agent", default="interactionnet")
    p.add_argument("--agent-config", default=None)
    p.add_argument("--workers", type=int, default=workers)
    p.add_argument("--game-s", type=float, default=game_s)
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--out", type=Path, default=doc, help="docs file to write the section to")
    p.add_argument("--no-write", action="store_true")


def record_routes(p: argparse.ArgumentParser, args: argparse.Namespace) -> list:
    """The suite's routes, after checking the options of :func:`add_record_args` (a bad one
    exits through ``p.error``)."""
    from routes import load_suite

    routes = load_suite(args.suite).routes
    if (not all(0 <= i < len(routes) for i in args.routes) or args.game_s <= 0
            or args.rounds < 1 or args.workers < 1):
        p.error(f"--routes must be in 0..{len(routes) - 1}, --game-s > 0, --rounds >= 1 "
                "and --workers >= 1")
    return list(routes)
