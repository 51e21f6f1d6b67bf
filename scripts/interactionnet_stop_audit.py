"""Audit InteractionNet's collision stops against recorded ground truth (held-out frames).

    .venv/bin/python scripts/interactionnet_stop_audit.py --data data/perf-training \
        [--checkpoint PT] [--every 4] [--set FIELD=VALUE ...]

On every ``--every``-th frame of an ``ib-collect`` directory, the model runs as the agent
runs it (the agent's detection floors, no BEV map), and the collision-aware controller's
check (``CollisionAwareController.check_collision``) is made twice with the model's own
plan: against the predicted vehicles (what the agent does), and against the recorded
vehicles with their recorded futures (ground truth: every vehicle with a full recorded
future on the grid). Each frame falls in one class:

- ``clear``: neither check finds a collision;
- ``true stop``: both do (a real conflict with the plan, e.g. a queue ahead);
- ``false stop, phantom``: only the predicted check does, and the vehicle it hits is no
  recorded vehicle (no centre within ``--match-m``): a false detection;
- ``false stop, forecast``: only the predicted check does, with a real vehicle, which does
  not collide with the plan on its recorded future: its pose or forecast is wrong;
- ``missed``: only the ground-truth check does.

This tells a genuine queue from a false forecast, which a closed-loop probe without ground
truth cannot. ``--set`` replaces ``ControllerConfig`` fields, as the probe's does. The
audit classifies the check's hits: with ``approach_decel > 0`` a hit brakes only when it is
close (which depends on the ego's speed in closed loop), and the audit does not model that. The
frames are the expert's, so the situations are the expert's, not the
agent's: a lower bound on what the agent meets when it drives itself.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

CLASSES = ("clear", "true stop", "false stop, phantom", "false stop, forecast", "missed")


def classify(controller, pred, gt, match_m: float = 2.0) -> tuple[str, int]:
    """(class, step of the predicted hit or -1) of one frame.

    ``pred`` and ``gt`` are :class:`~agents.interactionnet.controller.PlanForControl` with
    the same plan: the predicted vehicles and the recorded ones.
    """
    hit, step = controller.check_collision(pred)
    gt_hit, _ = controller.check_collision(gt)
    if hit < 0:
        return ("missed" if gt_hit >= 0 else "clear"), -1
    if gt_hit >= 0:
        return "true stop", step
    if len(gt.others_pose) == 0:
        return "false stop, phantom", step
    d = np.linalg.norm(gt.others_pose[:, :2] - pred.others_pose[hit, :2], axis=1)
    return ("false stop, phantom" if d.min() > match_m else "false stop, forecast"), step


def main(argv: list[str] | None = None) -> int:
    """Run the audit and print the tally."""
    from agents.interactionnet.agent import DEFAULT_DET_MIN_SCORE
    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.controller import CollisionAwareController, PlanForControl
    from agents.interactionnet.controller_config import ControllerConfig, config_overrides
    from agents.interactionnet.dataset import InteractionNetDataset, collate
    from agents.interactionnet.model import InteractionNet

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--checkpoint",
                   default=str(ROOT / "agents/interactionnet/checkpoints/cpu.pt"))
    p.add_argument("--every", type=int, default=4)
    p.add_argument("--match-m", type=float, default=2.0)
    p.add_argument("--set", nargs="+", default=[], metavar="FIELD=VALUE",
                   help="ControllerConfig fields to replace, e.g. collision_steps=10")
    args = p.parse_args(argv)
    try:
        controller = CollisionAwareController(replace(ControllerConfig(),
                                                      **config_overrides(args.set)))
    except ValueError as e:
        p.error(f"--set {e}")
    torch.set_num_threads(1)
    model, _ = load_model(args.checkpoint, InteractionNet)
    model.config = replace(model.config, det_min_score=DEFAULT_DET_MIN_SCORE)
    ds = InteractionNetDataset(args.data, model.config, require_full_future=False)
    tally: Counter[str] = Counter()
    steps: dict[str, list[int]] = {c: [] for c in CLASSES}
    expert_speed: dict[str, list[float]] = {c: [] for c in CLASSES}  # m/s at the frame
    plan_speed: dict[str, list[float]] = {c: [] for c in CLASSES}  # mean planned m/s
    expert_hits = 0  # frames where the expert's own recorded future fails the check
    frames = range(0, len(ds), args.every)
    with torch.no_grad():
        for i in frames:
            batch, targets = collate([ds[i]], ds.projections)
            out, _ = model(batch, run_bev_seg=False)
            pred = PlanForControl.from_output(out)
            valid = targets.agent_valid[0].numpy()
            gt = replace(pred, others_future=targets.agent_future[0].numpy()[valid],
                         others_pose=targets.agent_pose[0].numpy()[valid],
                         others_size=targets.agent_size[0].numpy()[valid])
            kind, step = classify(controller, pred, gt, args.match_m)
            expert = replace(gt, plan=targets.ego_future[0].numpy())
            expert_hits += controller.check_collision(expert)[0] >= 0
            tally[kind] += 1
            steps[kind].append(step)
            expert_speed[kind].append(float(batch.speed[0]))
            path = np.concatenate([np.zeros((1, 2)), pred.plan])
            plan_speed[kind].append(float(np.linalg.norm(np.diff(path, axis=0), axis=1).mean()
                                          * model.config.waypoint_hz))
    n = len(frames)
    print(f"{args.data}: {n} frames, checkpoint {args.checkpoint}, floors "
          f"{DEFAULT_DET_MIN_SCORE}, controller overrides {config_overrides(args.set)}")
    print("class                  frames   share  median hit step  mean speed m/s: expert  plan")
    for c in CLASSES:
        k = tally[c]
        hit = f"{np.median(steps[c]):.0f}" if k and c not in ("clear", "missed") else "-"
        v = f"{np.mean(expert_speed[c]):.2f}" if k else "-"
        w = f"{np.mean(plan_speed[c]):.2f}" if k else "-"
        print(f"{c:<22} {k:>6}  {100 * k / max(n, 1):>5.1f} %  {hit:>15}  {v:>22}  {w:>4}")
    print(f"the expert's recorded future fails the same check against the recorded vehicles "
          f"on {expert_hits} of {n} frames ({100 * expert_hits / max(n, 1):.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
