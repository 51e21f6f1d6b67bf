"""Where the ego hit the layout: each layout contact of a run, placed on its planned route.

    .venv/bin/python scripts/layout_contacts.py results/matrix/town05-short-like/interactionnet \
        [more run directories] [--after-m 40] [--kind layout|pedestrian|vehicle]

For every ``collisions_layout`` event of every record (``metrics.io.read_run``), the script
finds its foot point on the route's dense plan (``RouteGeometry.project`` of
``TownMap.plan_route`` on the suite's keypoints, the plan the agent was given) and prints the
distance to it, the arc length there, what was hit (sidewalk, verge or building, from the id
bases of ``harness.world.collisions``; a parked car otherwise) and the last turn command of the
plan within ``--after-m`` metres before that point. The summary line counts the contacts that
follow a left or right turn: contacts far from the route just after a turn are an agent that
ran wide off it, not a lane that touches the curb (that would be near the route, on a
straight). Each contact also has its side of the route (left or right of travel). It also
prints where the ego's centre was (the event's location, as CARLA's collision test records it)
against its nearest lane: on a lane and how far off its centre (the car's body reached over the
lane's edge: an edge clip), or off every lane (it ran off). The summary line counts the sides
and both. ``--kind pedestrian`` (or ``vehicle``) places that run's pedestrian (vehicle)
collisions the same way instead: whether the ego was on the road when it hit them.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import NamedTuple

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.route_geometry import RouteGeometry  # noqa: E402
from harness.world.collisions import BUILDING_ID, SIDEWALK_ID, VERGE_ID  # noqa: E402
from harness.world.layout import RoadOption  # noqa: E402
from metrics.records import EventKind  # noqa: E402

TURNS = (RoadOption.LEFT, RoadOption.RIGHT)
KINDS = {"layout": EventKind.COLLISION_LAYOUT, "pedestrian": EventKind.COLLISION_PEDESTRIAN,
         "vehicle": EventKind.COLLISION_VEHICLE}


class Contact(NamedTuple):
    """One collision event placed on its route."""

    route_id: str
    repetition: int
    what: str  # sidewalk, verge, building, parked car; or pedestrian / vehicle
    dist_m: float  # from the route's plan
    side: str  # left or right of the direction of travel
    arc_m: float  # the foot point's arc length on the plan
    turn: str  # the last turn command within after_m before it, or "-"
    lane_offset_m: float | None  # from the nearest lane's centre; None: off every lane


def what(other_id: int | None) -> str:
    """The kind of layout thing behind a contact's id (see ``harness.world.collisions``)."""
    if other_id is None or other_id < SIDEWALK_ID:
        return "parked car"
    return "sidewalk" if other_id < VERGE_ID else "verge" if other_id < BUILDING_ID else "building"


def place(route: RouteGeometry, xy: tuple[float, float], after_m: float
          ) -> tuple[float, float, RoadOption | None, str]:
    """(distance to the route in m, arc length of the foot point in m, last turn within
    ``after_m`` metres of route before it, side of the route: ``left`` or ``right`` of the
    direction of travel)."""
    s, lateral, dist = route.project(np.asarray(xy, float)[:2], 0, len(route.s) - 1)
    back = route.commands[(route.s >= s[0] - after_m) & (route.s <= s[0])]
    turns = [RoadOption(int(c)) for c in back if int(c) in TURNS]
    side = "left" if lateral[0] > 0 else "right"
    return float(dist[0]), float(s[0]), turns[-1] if turns else None, side


def lane_offset(town, xy: tuple[float, float]) -> float | None:
    """The ego centre's offset from the centre of its nearest lane (m, unsigned), or None
    when it is on no lane's surface (``TownMap.lane_at``)."""
    q = town.lane_at(xy)
    return abs(q.lateral) if q is not None and q.on_lane else None


def contacts(run_dir: Path, after_m: float, kind: str = "layout") -> list[Contact]:
    """The run's collisions of ``kind`` (a key of ``KINDS``), placed on their routes."""
    from harness.world.towns import get_town
    from metrics.io import read_run
    from routes import load_suite

    results, meta = read_run(run_dir)
    specs = {r.route_id: r for r in load_suite(meta.suite).routes}
    plans: dict[str, RouteGeometry] = {}
    rows = []
    for r in sorted(results, key=lambda r: (int(r.route_id) if r.route_id.isdigit() else 0,
                                            r.route_id, r.repetition)):
        for e in r.events:
            if e.kind is not KINDS[kind]:
                continue
            if r.route_id not in plans:
                spec = specs[r.route_id]
                plans[r.route_id] = RouteGeometry.from_dense(
                    get_town(spec.town).plan_route(spec.keypoints))
            dist, i, turn, side = place(plans[r.route_id], e.location[:2], after_m)
            off = lane_offset(get_town(r.town), (e.location[0], e.location[1]))
            rows.append(Contact(r.route_id, r.repetition,
                                what(e.other_id) if kind == "layout" else kind, dist, side, i,
                                turn.name.lower() if turn else "-", off))
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print each run's layout contacts and how many follow a turn."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("run_dirs", type=Path, nargs="+", help="ib-eval run directories")
    p.add_argument("--after-m", type=float, default=40.0,
                   help="how far back along the route a turn counts (m, default 40)")
    p.add_argument("--kind", choices=sorted(KINDS), default="layout",
                   help="which collisions to place (default layout)")
    args = p.parse_args(argv)
    missing = [d for d in args.run_dirs if not (d / "results.json").is_file()]
    if missing:
        print(f"layout_contacts: no results.json in {missing[0]}; pass ib-eval run "
              "directories, such as results/matrix/town05-short-like/interactionnet",
              file=sys.stderr)
        return 2
    total, after_turn, on_lane, right = 0, Counter(), 0, 0
    for run in args.run_dirs:
        rows = contacts(run, args.after_m, args.kind)
        print(f"{run}: {len(rows)} {args.kind} contacts")
        for c in rows:
            off = c.lane_offset_m
            where = "off every lane" if off is None else f"on a lane, {off:.2f} m off its centre"
            print(f"  route {c.route_id:>3} rep {c.repetition}  {c.what:<10} {c.dist_m:5.1f} m "
                  f"{c.side:<5} of the route at {c.arc_m:4.0f} m  turn within "
                  f"{args.after_m:g} m before: {c.turn:<5}  ego centre {where}")
        total += len(rows)
        after_turn.update(c.turn for c in rows if c.turn != "-")
        on_lane += sum(c.lane_offset_m is not None for c in rows)
        right += sum(c.side == "right" for c in rows)
    n_turn = sum(after_turn.values())
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(after_turn.items())) or "none"
    print(f"all runs: {total} {args.kind} contacts, {n_turn} within {args.after_m:g} m after a "
          f"turn ({kinds}); ego centre on a lane {on_lane}, off every lane {total - on_lane}; "
          f"right of the route {right}, left {total - right}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
