"""How far background cars drive from their lane's centre line, by kind of lane.

    .venv/bin/python scripts/lane_tracking.py [--route 1] [--ticks 600] [--world v1]

The ego stands braking at the start of ``longest6-like`` route ``--route`` while the
route's traffic drives for ``--ticks`` ticks. Every tick, every car that is not changing
lanes and is inside its lane's length adds its lateral offset to its lane's kind: a road,
a straight junction connector, or a curved one (a turn). For the turns it also gives the
signed offset from the arc (the distance to the arc's centre minus its radius: negative is
inside the turn, where the heading-pursuit steering, which aims at the route's heading
``speed * TAU_PURSUIT + 0.5`` m ahead, cuts the corner).
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from harness.world.config import WORLD_VERSIONS
from harness.world.control import VehicleControl
from harness.world.world import World
from routes import load_suite


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--route", type=int, default=1)
    p.add_argument("--ticks", type=int, default=600)
    p.add_argument("--world", choices=list(WORLD_VERSIONS), default="v1")
    args = p.parse_args(argv)
    route = load_suite("longest6-like").routes[args.route]
    world = World(WORLD_VERSIONS[args.world])
    world.reset(route, route.seed)
    offsets, radial = defaultdict(list), []
    for _ in range(args.ticks):
        world.step(VehicleControl(brake=1.0))
        for car in world.traffic.vehicles:
            info = world.graph.info(car.lane_index)
            s, lat = info.lane.local_coordinates(car.position)
            if car.changing_from is not None or not 0.0 < s < info.length:
                continue
            turn = info.curvature > 1e-3
            kind = "turn" if turn else ("straight connector" if info.junction_id is not None
                                        else "road")
            offsets[kind].append(abs(float(lat)))
            if turn and hasattr(info.lane, "center"):
                d = float(np.hypot(*(np.asarray(car.position) - info.lane.center)))
                radial.append(d - float(info.lane.radius))
    print(f"route {route.route_id} ({route.town}), world {args.world}, {args.ticks} ticks")
    for kind, xs in sorted(offsets.items()):
        a = np.array(xs)
        print(f"{kind:>18}: {len(a):6d} car-ticks, |offset| mean {a.mean():.2f} m, "
              f"95th pct {np.percentile(a, 95):.2f} m, max {a.max():.2f} m")
    if radial:
        r = np.array(radial)
        print(f"{'turns, signed':>18}: mean {r.mean():+.2f} m (inside < 0), "
              f"share inside {np.mean(r < 0):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
