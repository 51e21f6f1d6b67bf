"""How far each record got against the first turn of its route.

    .venv/bin/python scripts/first_turn.py results/matrix/longest6-like/interactionnet \
        [more run directories]

For every record of a run (``metrics.io.read_run``), the metres it completed are RC/100 x the
route's length (the result_parser's km driven, ``RouteResult.km_driven``). The route's first
turn is the first run of LEFT or RIGHT commands on the dense plan the agent was given
(``TownMap.plan_route`` on the suite's keypoints; straight crossings and lane follows are not
turns). Each record then ended before the turn, inside it or past it, or its route has no
turn. Per town, the script prints the mean completed metres, the mean arc length where the
first turn starts (over the routes that have one), and those four counts; the last line of a
run also splits the records that ended before the turn by how far short of it they stopped,
and says how far past the turn's end the others got.
A run whose records all end before their first turn has its route completion set by where the
turns are, not by the length of the route. A last line splits the records that did not
complete by how far ahead of where they ended the route next enters a junction (a lane of
``TownMap.junction_of_lane``, any movement through it): stops at junctions are near one.
Another splits them by the route scenarios (``routes.spec.ScenarioSpec``) whose trigger lies
within ``SCENARIO_WINDOW_M`` before where they ended: a stop with none there is a stop in
ordinary traffic, not at one of the suite's scenarios (the window is the ``lane_obstacle``
default reach, 40 m ahead of the trigger plus 100 m to give up; the other kinds act sooner).
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from harness.world.layout import RoadOption  # noqa: E402
from metrics.records import RouteStatus  # noqa: E402

TURNS = (int(RoadOption.LEFT), int(RoadOption.RIGHT))
SHORT_BINS_M = (20.0, 200.0)  # "ended before the turn" split: within 20 m, 20-200 m, more
JUNCTION_BINS_M = (20.0, 80.0)  # "next junction ahead" split: within 20 m, 20-80 m, more
SCENARIO_WINDOW_M = 140.0  # a scenario triggered this far before the end counts as "near"


def first_turn(commands: np.ndarray, s: np.ndarray) -> tuple[float, float] | None:
    """(start, end) arc length in m of the first run of turn commands, or None without one.

    ``commands`` (M,) RoadOption values of the dense plan's points, ``s`` (M,) their arc
    lengths, m. The end is the arc length of the run's last point."""
    runs = spans(np.isin(commands, TURNS), s)
    return runs[0] if runs else None


def spans(mask: np.ndarray, s: np.ndarray) -> tuple[tuple[float, float], ...]:
    """(first, last) arc lengths in m of each run of True in ``mask`` (M,) bool per dense
    point, ``s`` (M,) their arc lengths."""
    edge = np.diff(np.r_[0, mask.astype(int), 0])
    starts, stops = np.flatnonzero(edge == 1), np.flatnonzero(edge == -1) - 1
    return tuple((float(s[i]), float(s[j])) for i, j in zip(starts, stops))


@dataclass(frozen=True)
class Row:
    """One record against its route (arc lengths along the route's dense plan, m): where it
    ended, the first turn, the junction stretches and the scenario triggers."""

    route_id: str
    repetition: int
    town: str
    done_m: float
    turn: tuple[float, float] | None
    completed: bool = False
    junctions: tuple[tuple[float, float], ...] = ()
    scenarios: tuple[tuple[str, float], ...] = ()  # (kind, trigger arc length m)

    @property
    def near_scenarios(self) -> tuple[str, ...]:
        """Kinds (sorted, unique) of the scenarios triggered within ``SCENARIO_WINDOW_M``
        before where the record ended."""
        return tuple(sorted({k for k, t in self.scenarios
                             if t <= self.done_m <= t + SCENARIO_WINDOW_M}))

    @property
    def to_junction(self) -> float | None:
        """Metres from where the record ended to the next junction entry ahead (0 inside a
        junction), or None with no junction ahead."""
        if any(a <= self.done_m <= b for a, b in self.junctions):
            return 0.0
        ahead = [a - self.done_m for a, _ in self.junctions if a >= self.done_m]
        return min(ahead) if ahead else None

    @property
    def where(self) -> str:
        """'before', 'inside' or 'past' the first turn, or 'no turn' on a route without one."""
        if self.turn is None:
            return "no turn"
        if self.done_m >= self.turn[1]:
            return "past"
        return "before" if self.done_m < self.turn[0] else "inside"


def rows(run_dir: Path) -> list[Row]:
    """A ``Row`` per record of the run directory, in route and repetition order."""
    from agents.route_geometry import RouteGeometry
    from harness.world.towns import get_town
    from metrics.io import read_run
    from routes import load_suite

    results, meta = read_run(run_dir)
    specs = {r.route_id: r for r in load_suite(meta.suite).routes}
    turns: dict[str, tuple[float, float] | None] = {}
    entries: dict[str, tuple[tuple[float, float], ...]] = {}
    out = []
    for r in sorted(results, key=lambda r: (int(r.route_id) if r.route_id.isdigit() else 0,
                                            r.route_id, r.repetition)):
        if r.route_id not in turns:
            spec = specs[r.route_id]
            town = get_town(spec.town)
            plan = town.plan_route(spec.keypoints)
            s = RouteGeometry.from_dense(plan).s
            turns[r.route_id] = first_turn(plan.commands, s)
            inside = np.array([town.junction_of_lane(li) is not None for li in plan.lane_indices])
            entries[r.route_id] = spans(inside, s)  # junction (entry, exit)
        out.append(Row(r.route_id, r.repetition, r.town, 1000.0 * r.km_driven,
                       turns[r.route_id], r.status is RouteStatus.COMPLETED, entries[r.route_id],
                       tuple((sc.kind, sc.trigger_s) for sc in specs[r.route_id].scenarios)))
    return out


def counts(table: list[Row]) -> dict[str, int]:
    """How many rows ended before, inside and past the first turn, and how many had none."""
    return {w: sum(r.where == w for r in table) for w in ("before", "inside", "past", "no turn")}


def report(name: str, table: list[Row]) -> list[str]:
    """The lines printed for one run."""
    lines = [f"{name}: {len(table)} records"]
    by_town: dict[str, list[Row]] = defaultdict(list)
    for row in table:
        by_town[row.town].append(row)
    for town in sorted(by_town):
        t = by_town[town]
        starts = [r.turn[0] for r in t if r.turn is not None]
        start = f"{np.mean(starts):6.0f} m" if starts else "  none"
        n = counts(t)
        done = np.mean([r.done_m for r in t])
        lines.append(f"  {town:<8} {len(t):3d} records  completed {done:6.0f} m  first turn at "
                     f"{start}  ended before it {n['before']:3d}, inside it {n['inside']:3d}, "
                     f"past it {n['past']:3d}, no turn {n['no turn']:3d}")
    short = [r.turn[0] - r.done_m for r in table if r.where == "before"]
    a, b = SHORT_BINS_M
    n = counts(table)
    split = (f"short of it by under {a:g} m {sum(x < a for x in short)}, {a:g}-{b:g} m "
             f"{sum(a <= x < b for x in short)}, {b:g} m or more {sum(x >= b for x in short)}")
    beyond = [r.done_m - r.turn[1] for r in table if r.where == "past"]
    past = f" (by {min(beyond):.1f}-{max(beyond):.1f} m past its end)" if beyond else ""
    lines.append(f"  all      ended before the first turn {n['before']} ({split}), inside it "
                 f"{n['inside']}, past it {n['past']}{past}, on a route with no turn "
                 f"{n['no turn']}")
    for label, part in (("with a turn", [r for r in table if r.turn is not None]),
                        ("with no turn", [r for r in table if r.turn is None])):
        if part:
            lines.append(f"  all      on routes {label}: {len(part)} records, completed "
                         f"{np.mean([r.done_m for r in part]):.0f} m on average")
    failed = [r.to_junction for r in table if not r.completed]
    a, b = JUNCTION_BINS_M
    near = [x for x in failed if x is not None]
    split = (f"inside one {sum(x == 0 for x in near)}, under {a:g} m before one "
             f"{sum(0 < x < a for x in near)}, {a:g}-{b:g} m "
             f"{sum(a <= x < b for x in near)}, {b:g} m or more {sum(x >= b for x in near)}")
    lines.append(f"  all      {len(failed)} did not complete; from where they ended to the next "
                 f"junction: {split}, none {len(failed) - len(near)}")
    kinds = Counter(k for r in table if not r.completed for k in r.near_scenarios)
    quiet = sum(not r.near_scenarios for r in table if not r.completed)
    named = ", ".join(f"{k} {n}" for k, n in sorted(kinds.items()))
    lines.append(f"  all      of those, with no scenario triggered within {SCENARIO_WINDOW_M:g} m "
                 f"before the end {quiet}; by the kinds triggered there (a record may count "
                 f"twice): {named or 'none'}")
    return lines


def main(argv: list[str] | None = None) -> int:
    """Print each run's records against their routes' first turns."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dirs", type=Path, nargs="+", help="ib-eval run directories")
    args = p.parse_args(argv)
    missing = [d for d in args.run_dirs if not (d / "results.json").is_file()]
    if missing:
        print(f"first_turn: no results.json in {missing[0]}; pass ib-eval run directories, "
              "such as results/matrix/longest6-like/interactionnet", file=sys.stderr)
        return 2
    for run in args.run_dirs:
        print("\n".join(report(str(run), rows(run))))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
