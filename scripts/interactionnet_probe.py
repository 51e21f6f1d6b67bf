"""Why InteractionNet brakes: drive one route and tally the controller's decisions.

    .venv/bin/python scripts/interactionnet_probe.py --suite smoke --route 0 --game-s 40 \
        [--repetition K] [--from-s T]

Runs ``InteractionNetAgent`` (the shipped checkpoint, or ``--checkpoint``) in the loop
``ib-eval`` uses, for ``--game-s`` simulated seconds, and samples the controller once per
game second: the ego speed, the plan's desired speed, the stop reason (none, plan, stop
head, collision, pedestrian) and, for a stop, which detection caused it. ``--set
FIELD=NUMBER ...`` replaces fields of the controller's ``ControllerConfig`` for the run.
Each sample also has the ego's signed distance from the route's plan (``off``, m, left of
the direction of travel positive) and that of the planned waypoint farthest from it
(``plan_off``): whether the model plans off the route, or the controller leaves a good plan.
``--repetition`` drives repetition K (seed ``route.seed + K``, as ``ib-eval`` does);
``--from-s`` leaves out the samples before that game time.
Prints the tally and one line per sample; the route ends as ``Simulation crashed`` at the
cut (the safety stop), which is not a fault.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from agents.interactionnet.agent import InteractionNetAgent  # noqa: E402
from agents.interactionnet.controller import (  # noqa: E402
    CollisionAwareController,
    ControllerConfig,
    config_overrides,
)
from agents.route_geometry import RouteGeometry  # noqa: E402

_LOG = "IB_PROBE_LOG"
_OVERRIDES = "IB_PROBE_CONTROLLER"


class ProbeAgent(InteractionNetAgent):
    """InteractionNetAgent that records a sample of its controller's decisions."""

    def setup(self, path_to_conf_file):
        super().setup(path_to_conf_file)
        self.samples: list[dict] = []
        if os.environ.get(_OVERRIDES):
            self.controller = CollisionAwareController(
                replace(ControllerConfig(), **json.loads(os.environ[_OVERRIDES])))

    def run_step(self, input_data, timestamp):
        control = super().run_step(input_data, timestamp)
        d, plan = self.last_debug, self._kept["plan"]
        if d is not None and (self.ticks - 1) % 20 == 0:  # 20 Hz ticks: once per game second
            speed = float(input_data["speed"][1]["speed"])
            pose, _ = self._pose(input_data)
            row = {"t": round(timestamp, 2), "speed": round(speed, 2),
                   "desired": round(d.desired_speed, 2), "stop": d.stop_reason.value,
                   "pose": [float(v) for v in pose],
                   "plan_w": np.asarray(self.plan, dtype=float).tolist()}
            if d.collision_with >= 0:
                row["vehicle_xy_yaw"] = [round(float(v), 1) for v in
                                         plan.others_pose[d.collision_with][:3]]
            if d.pedestrian_step >= 0 and len(plan.pedestrians):
                row["pedestrians_xy"] = [[round(float(v), 1) for v in p[:2]]
                                         for p in plan.pedestrians]
            self.samples.append(row)
        return control

    def destroy(self):
        Path(os.environ[_LOG]).write_text(json.dumps(self.samples))
        super().destroy()


def add_offsets(samples: list[dict], route: RouteGeometry) -> None:
    """Replace each sample's world pose and plan by ``off`` and ``plan_off`` (in place): the
    signed lateral offsets from ``route`` (left of travel > 0, m)."""
    last = len(route.s) - 1
    for s in samples:
        s["off"] = round(float(route.project(np.asarray(s.pop("pose"))[:2], 0, last)[1][0]), 2)
        plan = np.asarray(s.pop("plan_w"), float).reshape(-1, 2)  # (T, 2) world, m
        offs = route.project(plan, 0, last)[1] if len(plan) else np.zeros(0)
        s["plan_off"] = round(float(offs[np.abs(offs).argmax()]), 2) if len(offs) else None


def main(argv: list[str] | None = None) -> int:
    """Drive, tally, print."""
    from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode
    from routes import load_suite

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="smoke")
    p.add_argument("--route", type=int, default=0, help="route index in the suite")
    p.add_argument("--repetition", type=int, default=0, help="repetition (seed offset)")
    p.add_argument("--game-s", type=float, default=40.0)
    p.add_argument("--from-s", type=float, default=0.0, help="print samples from this time")
    p.add_argument("--checkpoint", help="default: the shipped checkpoint")
    p.add_argument("--set", nargs="+", default=[], metavar="FIELD=NUMBER",
                   help="ControllerConfig fields to replace for the run, e.g. margin_moving=0.25")
    args = p.parse_args(argv)
    log = Path(os.environ.get("TMPDIR", "/tmp")) / f"ib-probe-{os.getpid()}.json"
    os.environ[_LOG] = str(log)
    try:
        overrides = config_overrides(args.set)
    except ValueError as e:
        p.error(f"--set {e}")
    os.environ[_OVERRIDES] = json.dumps(overrides)
    route = load_suite(args.suite).routes[args.route]
    res = run_episode(EpisodeTask(args.route, args.repetition, route), EpisodeConfig(
        agent=f"{Path(__file__).resolve()}:ProbeAgent", agent_config=args.checkpoint,
        max_game_s=args.game_s))
    if not log.is_file():
        print(f"interactionnet_probe: the route failed before driving: {res.status.value}",
              file=sys.stderr)
        return 2
    samples = json.loads(log.read_text())
    log.unlink()
    from harness.world.towns import get_town

    plan = get_town(route.town).plan_route(route.keypoints)
    add_offsets(samples, RouteGeometry.from_dense(plan))
    print(f"{args.suite} route {route.route_id}: {res.route_completion:.1f} % RC after "
          f"{res.duration_game_s:.0f} game s; stop reasons over {len(samples)} samples: "
          f"{dict(collections.Counter(s['stop'] for s in samples))}")
    for s in samples:
        if s["t"] >= args.from_s:
            print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
