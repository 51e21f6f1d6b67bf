"""Why InteractionNet brakes: drive one route and tally the controller's decisions.

    .venv/bin/python scripts/interactionnet_probe.py --suite smoke --route 0 --game-s 40 \
        [--repetition K] [--from-s T] [--truth]

Runs ``InteractionNetAgent`` (the shipped checkpoint, or ``--checkpoint``) in the loop
``ib-eval`` uses, for ``--game-s`` simulated seconds, and samples the controller once per
game second: the ego speed, the behaviour command (``cmd``) and the GNSS target (``target``,
the ego frame of the detections, m), the plan's last waypoint in that frame (``plan_end``,
as the model planned it at its last camera frame), the controller's preview point
(``aim``, same frame) and steer, the plan's desired speed, the
stop reason (none, plan, stop head, collision, pedestrian), the stop head's probability
(``stop_p``), whether the stuck rule forced a start (``forced``; ``--set
stuck_ticks=600``), for a stop which detection caused it, and with the approach rule
(``--set approach_decel=2``) the speed cap of a predicted hit (``cap``).
``--set FIELD=NUMBER ...`` replaces fields of the controller's ``ControllerConfig`` for
the run.
Each sample also has the ego's signed distance from the route's plan (``off``, m, left of
the direction of travel positive) and that of the planned waypoint farthest from it
(``plan_off``): whether the model plans off the route, or the controller leaves a good plan.
``--repetition`` drives repetition K (seed ``route.seed + K``, as ``ib-eval`` does);
``--from-s`` leaves out the samples before that game time. With ``--truth`` the probe also
reads the ground truth (the agent is moved to the PRIVILEGED track, so ``input_data`` gains
``"privileged"``; the model reads only its declared sensors and drives exactly as without it)
and each sample lists the ``--truth-max`` true actors nearest to the ego within
``--truth-radius`` m (defaults ``TRUTH_MAX``, ``TRUTH_RADIUS_M``), nearest first, in
the ego frame of the detections (``vehicle_xy_yaw``: x ahead, y to the right, yaw clockwise):
``[x, y, yaw, speed m/s, class]``, and ``hazard``, the true governing light or stop sign
ahead, ``[kind, light state, m to its stop line]`` (None without one). A collision stop's
sample then also has ``cause_truth``, the true actor nearest to the detection that caused
it (any distance from the ego), with its distance from that detection appended, and a
second line sums them up (:func:`summarise_causes`): how many causes a true actor explains
within ``MATCH_M``, of which classes, and how fast and how far ahead those actors really
were.
Prints the tally and one line per sample; the route ends as ``Simulation crashed`` at the
cut (the safety stop), which is not a fault.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import sys
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from agents.api import Track  # noqa: E402
from agents.interactionnet.agent import InteractionNetAgent, _to_ego  # noqa: E402
from agents.interactionnet.config import Behavior  # noqa: E402
from agents.interactionnet.controller import CollisionAwareController  # noqa: E402
from agents.interactionnet.controller_config import (  # noqa: E402
    ControllerConfig,
    config_overrides,
)
from agents.route_geometry import RouteGeometry  # noqa: E402

_LOG = "IB_PROBE_LOG"
_OVERRIDES = "IB_PROBE_CONTROLLER"
_TRUTH = "IB_PROBE_TRUTH"
TRUTH_RADIUS_M = 30.0
TRUTH_MAX = 4  # actors listed per sample
MATCH_M = 1.5  # a detection this close to a true actor is that actor
STILL_MPS = 0.5  # a matched actor slower than this stands


def truth_in_ego_frame(objects, ego_xy_yaw: tuple[float, float, float],
                       radius: float = TRUTH_RADIUS_M, k: int = TRUTH_MAX) -> list[list]:
    """The ``k`` nearest actors of ``objects`` (a ``harness.sensors.privileged.ObjectList``)
    within ``radius`` m of the ego, as ``[x ahead, y right, yaw, speed, class name]`` in the
    agent's ego frame (m; rad clockwise from the ego's heading; m/s), nearest first."""
    from harness.world.state import ActorClass

    eyaw = ego_xy_yaw[2]
    xy = np.stack([np.asarray(objects.x, float), np.asarray(objects.y, float)], axis=-1)
    local = _to_ego(xy, np.asarray(ego_xy_yaw, float))  # (N, 2) x ahead, y right
    fwd, right = local[:, 0], local[:, 1]
    dist = np.hypot(fwd, right)
    out = []
    for i in np.argsort(dist, kind="stable")[:k]:
        if dist[i] > radius:
            break
        rel = (eyaw - float(objects.yaw[i]) + np.pi) % (2 * np.pi) - np.pi  # clockwise
        name = ActorClass(int(objects.cls[i])).name.lower()
        out.append([round(float(fwd[i]), 1), round(float(right[i]), 1), round(rel, 1),
                    round(float(objects.speed[i]), 1), name])
    return out


def nearest_truth(objects, ego_xy_yaw: tuple[float, float, float], xy) -> list | None:
    """The true actor nearest to ego-frame point ``xy`` (x ahead, y right, m) as
    ``truth_in_ego_frame`` lists it, with its distance from ``xy`` (m) appended; None
    without actors."""
    rows = truth_in_ego_frame(objects, ego_xy_yaw, radius=float("inf"), k=len(objects.x))
    if not rows:
        return None
    off = [float(np.hypot(r[0] - xy[0], r[1] - xy[1])) for r in rows]
    k = int(np.argmin(off))
    return rows[k] + [round(off[k], 1)]


def summarise_causes(samples: list[dict]) -> str | None:
    """One line on the collision stops' causes against the truth (None without any)."""
    # a hit only caps the speed under the approach rule: count the samples that stopped
    stops = [s for s in samples if "cause_truth" in s and s["stop"] == "collision"]
    if not stops:
        return None
    hits = [s["cause_truth"] for s in stops if s["cause_truth"] is not None
            and s["cause_truth"][5] <= MATCH_M]
    if not hits:
        return f"collision stops {len(stops)}: no cause within {MATCH_M:g} m of a true actor"
    kinds = dict(collections.Counter(h[4] for h in hits))
    speed = np.array([h[3] for h in hits])
    ahead = np.array([h[0] for h in hits])
    return (f"collision stops {len(stops)}: the cause is within {MATCH_M:g} m of a true actor in "
            f"{len(hits)} {kinds}; their true speed: median {np.median(speed):.1f} m/s, under "
            f"{STILL_MPS:g} m/s in {int((speed < STILL_MPS).sum())}; median {np.median(ahead):.1f}"
            f" m ahead (range {ahead.min():.1f}-{ahead.max():.1f})")


class ProbeAgent(InteractionNetAgent):
    """InteractionNetAgent that records a sample of its controller's decisions."""

    def setup(self, path_to_conf_file):
        super().setup(path_to_conf_file)
        self.samples: list[dict] = []
        if os.environ.get(_OVERRIDES):
            self.controller = CollisionAwareController(
                replace(ControllerConfig(), **json.loads(os.environ[_OVERRIDES])))
        self._truth = json.loads(os.environ[_TRUTH]) if os.environ.get(_TRUTH) else None
        if self._truth:
            self.track = Track.PRIVILEGED  # adds input_data["privileged"]; no BEV

    def run_step(self, input_data, timestamp):
        control = super().run_step(input_data, timestamp)
        d, plan = self.last_debug, self._kept["plan"]
        if d is not None and (self.ticks - 1) % 20 == 0:  # 20 Hz ticks: once per game second
            speed = float(input_data["speed"][1]["speed"])
            pose, _ = self._pose(input_data)
            row = {"t": round(timestamp, 2), "speed": round(speed, 2),
                   "desired": round(d.desired_speed, 2), "stop": d.stop_reason.value,
                   "cmd": Behavior(self.command).name.lower(),
                   "pose": [float(v) for v in pose],
                   "target": [round(float(v), 1) for v in _to_ego(self.target, pose)],
                   "plan_w": np.asarray(self.plan, dtype=float).tolist(),
                   "plan_end": [round(float(v), 1) for v in plan.plan[-1]],
                   "aim": [round(v, 1) for v in d.aim_point], "steer": round(control.steer, 2),
                   "stop_p": round(float(plan.stop_probability), 2), "forced": d.forced}
            if math.isfinite(d.speed_cap):  # approach rule: a hit ahead caps the speed
                row["cap"] = round(d.speed_cap, 2)
            if d.collision_with >= 0:
                row["vehicle_xy_yaw"] = [round(float(v), 1) for v in
                                         plan.others_pose[d.collision_with][:3]]
            if "privileged" in input_data:
                view = input_data["privileged"][1]
                ego = (view.ego.x, view.ego.y, view.ego.yaw)
                row["truth"] = truth_in_ego_frame(view.objects, ego, **self._truth)
                hz = view.hazard
                row["hazard"] = None if hz is None else [
                    hz.kind.value, None if hz.state is None else hz.state.name.lower(),
                    round(float(hz.distance), 1)]
                if "vehicle_xy_yaw" in row:
                    row["cause_truth"] = nearest_truth(view.objects, ego,
                                                       row["vehicle_xy_yaw"][:2])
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
    p.add_argument("--truth", action="store_true",
                   help="also list the true actors near the ego in each sample")
    p.add_argument("--truth-radius", type=float, default=TRUTH_RADIUS_M,
                   help="m around the ego (with --truth)")
    p.add_argument("--truth-max", type=int, default=TRUTH_MAX,
                   help="actors per sample (with --truth)")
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
    os.environ[_TRUTH] = json.dumps({"radius": args.truth_radius, "k": args.truth_max}
                                    ) if args.truth else ""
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
    causes = summarise_causes(samples)
    if causes:
        print(causes)
    for s in samples:
        if s["t"] >= args.from_s:
            print(json.dumps(s))
    return 0


if __name__ == "__main__":
    sys.exit(main())
