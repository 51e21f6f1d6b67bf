"""Where the navigator shows a turn's command, against where the turn is.

    .venv/bin/python scripts/command_timing.py --suite town05-short-like [--max-routes N] \
        [--hold-turns]

For each route the dense route is planned as the runner plans it (``TownMap.plan_route`` on
the suite's keypoints) and downsampled by the leaderboard rule (``agents.api.downsample_route``,
every ``PLAN_SAMPLE_M`` m and at every command change), which is the plan the agent and the
collector get. ``RouteNavigator`` (the GNSS target and behaviour command of the agent and of
the collector's labels) is then stepped along the dense points, as an ego that drives on the
route's centre line. For each turn (a run of LEFT or RIGHT points of the dense route) the
script prints the turn's arc-length span and the span where the navigator gives that turn's
command, from 80 m before the turn to its end. The summary line counts the turns whose command
is shown anywhere inside the turn, and gives the median gap from the last point that shows
the command to the turn's start.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

LOOK_BEFORE_M = 80.0
"""How far before a turn a shown command counts as that turn's."""


@dataclass(frozen=True)
class TurnTiming:
    """One turn of a route and where its command is shown (arc lengths, m).

    Attributes:
        kind: ``"LEFT"`` or ``"RIGHT"``.
        start_m / end_m: the turn's first and last dense point.
        shown_from_m / shown_to_m: first and last point, within ``LOOK_BEFORE_M`` before the
            turn up to its end, where the navigator gives the turn's command (nan: never).
        shown_inside: whether any point of the turn itself shows it.
    """

    kind: str
    start_m: float
    end_m: float
    shown_from_m: float
    shown_to_m: float
    shown_inside: bool


def turn_timings(points: np.ndarray, commands: np.ndarray, keep: list[int],
                 navigator_config=None) -> list[TurnTiming]:
    """The turns of a dense route and where its navigator shows their commands.

    Args:
        points: (N, 2) dense route points, m. commands: (N,) ``RoadOption`` values.
        keep: indices of the downsampled plan the agent gets.
        navigator_config: a ``NavigatorConfig`` (default: the agent's).
    """
    from agents.interactionnet.navigation import RouteNavigator
    from harness.world.layout import RoadOption

    points = np.asarray(points, dtype=float)
    commands = np.asarray(commands, dtype=int)
    nav = RouteNavigator(points[keep], commands[keep], navigator_config)
    shown = np.array([nav.step(p)[1] for p in points])  # (N,) command at each dense point
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    out: list[TurnTiming] = []
    for option in (RoadOption.LEFT, RoadOption.RIGHT):
        idx = np.flatnonzero(commands == int(option))
        for run in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if len(idx) else []:
            a, b = run[0], run[-1]
            near = np.flatnonzero((shown == int(option)) & (s >= s[a] - LOOK_BEFORE_M)
                                  & (s <= s[b]))
            out.append(TurnTiming(
                kind=option.name, start_m=float(s[a]), end_m=float(s[b]),
                shown_from_m=float(s[near[0]]) if len(near) else math.nan,
                shown_to_m=float(s[near[-1]]) if len(near) else math.nan,
                shown_inside=bool(((near >= a) & (near <= b)).any())))
    return sorted(out, key=lambda t: t.start_m)


def main(argv: list[str] | None = None) -> int:
    """Print each turn and the summary."""
    from agents.api import AutonomousAgent, downsample_route
    from harness.runner.plan import world_plan
    from harness.world.towns import get_town
    from routes import load_suite
    from routes.load import SuiteError

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="town05-short-like")
    p.add_argument("--max-routes", type=int, default=0, help="only the first N routes (0: all)")
    p.add_argument("--hold-turns", action="store_true", help="the navigator's hold_turns rule")
    args = p.parse_args(argv)
    from agents.interactionnet.navigation import NavigatorConfig

    nav_config = NavigatorConfig(hold_turns=args.hold_turns)
    try:
        suite = load_suite(args.suite)
    except SuiteError as e:  # one line at the edge: an unknown suite name or a bad file
        print(f"command_timing: {e}", file=sys.stderr)
        return 2
    routes = suite.routes[: args.max_routes] if args.max_routes > 0 else suite.routes
    turns: list[TurnTiming] = []
    for k, route in enumerate(routes):
        dense = get_town(route.town).plan_route(route.keypoints)
        keep = downsample_route(world_plan(dense), AutonomousAgent.PLAN_SAMPLE_M)
        for t in turn_timings(dense.points, dense.commands, keep, nav_config):
            shown = ("never" if math.isnan(t.shown_from_m)
                     else f"{t.shown_from_m:.0f}-{t.shown_to_m:.0f} m")
            print(f"route {k:>3} {route.town:<7} {t.kind:<5} turn {t.start_m:>6.0f}-"
                  f"{t.end_m:.0f} m  command shown {shown}{'  (inside)' if t.shown_inside else ''}")
            turns.append(t)
    gaps = [t.start_m - t.shown_to_m for t in turns
            if not math.isnan(t.shown_to_m) and not t.shown_inside]
    never = sum(math.isnan(t.shown_from_m) for t in turns)
    median = f"{np.median(gaps):.1f} m" if gaps else "-"
    rule = "hold_turns" if args.hold_turns else "default"
    inside = sum(t.shown_inside for t in turns)
    print(f"{args.suite} ({rule} rule): {len(turns)} turns on {len(routes)} routes; the command "
          f"is shown inside the turn on {inside}, never on {never}; median gap from its last "
          f"showing to the turn's start {median}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
