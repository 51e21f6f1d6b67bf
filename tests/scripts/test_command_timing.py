"""scripts/command_timing.py: where the navigator shows a turn's command, on an analytic route."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

from harness.world.layout import RoadOption

_ROOT = Path(__file__).resolve().parents[2]
_PATH = _ROOT / "scripts" / "command_timing.py"
_spec = importlib.util.spec_from_file_location("command_timing", _PATH)
ct = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = ct
_spec.loader.exec_module(ct)


def _route():
    # A straight line 1 m apart (the navigator reads only distances): follow to 99 m, a left
    # turn at 100-119 m, follow after it; the downsampled plan keeps 0, 50, the turn's first
    # point (100, LEFT), the first point after it (120, FOLLOW), 170 and the end.
    n = 221
    points = np.stack([np.arange(n, dtype=float), np.zeros(n)], -1)
    commands = np.full(n, int(RoadOption.LANEFOLLOW))
    commands[100:120] = int(RoadOption.LEFT)
    return points, commands, [0, 50, 100, 120, 170, 220]


def test_the_turn_command_is_shown_only_before_the_turn_with_lav_reach():
    points, commands, keep = _route()
    (turn,) = ct.turn_timings(points, commands, keep)
    # Reach 20 m: point 50 is reached at 30 m, so the target becomes the turn's point (LEFT)
    # there; that one is reached at 80 m, so from then on the target is the exit (FOLLOW).
    assert (turn.kind, turn.start_m, turn.end_m) == ("LEFT", 100.0, 119.0)
    assert (turn.shown_from_m, turn.shown_to_m, turn.shown_inside) == (30.0, 79.0, False)


def test_a_short_reach_shows_it_closer_and_none_never():
    from agents.interactionnet.navigation import NavigatorConfig

    points, commands, keep = _route()
    (turn,) = ct.turn_timings(points, commands, keep, NavigatorConfig(reach_m=4.0))
    assert (turn.shown_from_m, turn.shown_to_m, turn.shown_inside) == (46.0, 95.0, False)
    flat = np.full(len(points), int(RoadOption.LANEFOLLOW))
    assert ct.turn_timings(points, flat, keep) == []
    # A turn whose first point the plan does not keep is never shown.
    (hidden,) = ct.turn_timings(points, commands, [0, 50, 120, 170, 220])
    assert math.isnan(hidden.shown_from_m) and not hidden.shown_inside


def test_hold_turns_shows_it_through_the_turn():
    from agents.interactionnet.navigation import NavigatorConfig

    points, commands, keep = _route()
    (turn,) = ct.turn_timings(points, commands, keep, NavigatorConfig(hold_turns=True))
    assert (turn.shown_from_m, turn.shown_to_m, turn.shown_inside) == (30.0, 119.0, True)


def test_cli_prints_turns_and_a_clear_error():
    run = subprocess.run([sys.executable, str(_PATH), "--suite", "smoke", "--max-routes", "1"],
                         capture_output=True, text=True, cwd=_ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines()[-1].startswith("smoke (default rule): ")
    bad = subprocess.run([sys.executable, str(_PATH), "--suite", "nope"],
                         capture_output=True, text=True, cwd=_ROOT, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
