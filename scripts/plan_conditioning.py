"""Does InteractionNet's plan read its command and its target? An open-loop check.

    .venv/bin/python scripts/plan_conditioning.py --data data/train-aug \
        [--checkpoint agents/interactionnet/checkpoints/cpu.pt] [--routes 129 177 33 76] \
        [--turn-deg 30] [--every 1]

On the recorded frames (twins left out) of an ``ib-collect`` directory whose expert path over
the next 5 s is at least ``--min-path-m`` long, the model runs as the agent runs it (the
agent's detection floors, no BEV map) several times on the same sensors, with the inputs
that condition the plan changed:

- ``recorded``: the recorded command and target;
- ``LEFT`` / ``RIGHT`` / ``STRAIGHT`` / ``FOLLOW``: that command, the recorded target;
- ``target mirrored``: the recorded command, the target mirrored across the ego's heading
  (y -> -y);
- ``target ahead``: the recorded command, the target moved straight ahead at its distance;
- ``unrefined``: the recorded command's behaviour branch before the target refinement.

Frames are grouped by the expert's heading change over its future path (``left`` above
``--turn-deg`` degrees, ``right`` below minus that, ``straight`` within ``--straight-deg``).
Per group and condition it prints the plan's heading change (degrees, left positive; the
same measure as ``scripts/plan_vs_expert.py``) as mean ± standard error, then the recorded
commands and the mean target (ego frame, x ahead, y right, m). A plan that reads its
conditioning turns left under ``LEFT`` and right under ``RIGHT``, and follows a mirrored
target. Neighbouring frames are 0.25 s apart and not independent, so the standard errors
are smaller than the data warrant.
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter, defaultdict
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))

CONDITIONS = ("recorded", "LEFT", "RIGHT", "STRAIGHT", "FOLLOW", "target mirrored",
              "target ahead")


def conditioned_inputs(command: int, target: np.ndarray) -> tuple[list[int], np.ndarray]:
    """The commands (K,) and targets (K, 2) of :data:`CONDITIONS` for one frame's recorded
    ``command`` (a Behavior value) and ``target`` ((2,) ego frame, m)."""
    from agents.interactionnet.config import Behavior

    t = np.asarray(target, float)
    ahead = np.array([np.hypot(t[0], t[1]), 0.0])
    commands = [command, Behavior.LEFT, Behavior.RIGHT, Behavior.STRAIGHT, Behavior.FOLLOW,
                command, command]
    targets = np.stack([t, t, t, t, t, np.array([t[0], -t[1]]), ahead])
    return [int(c) for c in commands], targets


def group_of(turn_deg: float, turn: float, straight: float) -> str | None:
    """``left`` / ``right`` / ``straight`` for an expert heading change, or None between."""
    if turn_deg > turn:
        return "left"
    if turn_deg < -turn:
        return "right"
    if abs(turn_deg) <= straight:
        return "straight"
    return None


def plan_turns(model, batch, command: int, target: np.ndarray) -> dict[str, float]:
    """The plan's heading change (degrees, left > 0) under each of :data:`CONDITIONS` and
    ``unrefined``, for ``batch``: one frame collated ``len(CONDITIONS)`` times, whose
    recorded ``command`` and ``target`` ((2,) ego frame, m) are given."""
    from plan_vs_expert import heading_change_deg

    commands, tps = conditioned_inputs(command, target)
    batch = replace(batch, command=torch.tensor(commands, dtype=torch.long),
                    target_point=torch.from_numpy(tps.astype(np.float32)))
    res, _ = model(batch, run_bev_seg=False, all_branches=True)
    plans = res.jpp.ego_plan.numpy().astype(float)  # (K, T, 2)
    turns = {name: heading_change_deg(plan) for name, plan in zip(CONDITIONS, plans,
                                                                  strict=True)}
    unrefined = res.jpp.ego_branches[0, command].numpy().astype(float)  # (T, 2)
    turns["unrefined"] = heading_change_deg(unrefined)
    return turns


def prefilter(index, rows: np.ndarray, args, frames_per_second: float) -> list[int]:
    """The dataset rows worth loading: every ``--every``-th of ``rows`` whose recorded yaw
    changes by more than ``--turn-deg`` - 10 degrees over the next 5 s (the index's poses,
    ``frames_per_second`` the collection's rate), plus at most ``--max-straight`` evenly
    spaced others (the exact groups are set later from the recorded future)."""
    yaw = index["ego_yaw"].to_numpy(float)
    route = index["route"].astype(str).to_numpy()
    frame = index["index"].to_numpy(int)
    by_key = {(r, f): j for j, (r, f) in enumerate(zip(route, frame, strict=True))}
    steps = int(round(5.0 * frames_per_second))
    turning, other = [], []
    for j in rows[::args.every]:
        later = by_key.get((route[j], frame[j] + steps))
        if later is None:
            continue
        dyaw = np.degrees(np.angle(np.exp(1j * (yaw[later] - yaw[j]))))
        (turning if abs(dyaw) > args.turn_deg - 10.0 else other).append(int(j))
    if len(other) > args.max_straight:
        other = [other[k] for k in np.linspace(0, len(other) - 1, args.max_straight).astype(int)]
    return sorted(turning + other)


def measure(model, ds, frames: list[int], args) -> dict[str, dict]:
    """Per group: the plan turns per condition, the recorded commands and the targets."""
    from plan_vs_expert import heading_change_deg, path_length

    from agents.interactionnet.config import Behavior
    from agents.interactionnet.dataset import collate

    k = len(CONDITIONS)
    out: dict[str, dict] = defaultdict(lambda: {"turns": defaultdict(list), "cmd": Counter(),
                                                "target": []})
    with torch.no_grad():
        for i in frames:
            item = ds[i]
            batch, targets = collate([item] * k, ds.projections)
            expert = targets.ego_future[0].numpy().astype(float)  # (T, 2)
            if path_length(expert) < args.min_path_m:
                continue
            g = group_of(heading_change_deg(expert), args.turn_deg, args.straight_deg)
            if g is None:
                continue
            rec = out[g]
            turns = plan_turns(model, batch, item.command, item.target_point.numpy())
            for name, turn in turns.items():
                rec["turns"][name].append(turn)
            rec["turns"]["expert"].append(heading_change_deg(expert))
            rec["cmd"][Behavior(item.command).name] += 1
            rec["target"].append(item.target_point.numpy().astype(float))
    return out


def _mean_se(v: list[float]) -> str:
    a = np.asarray(v, float)
    se = a.std(ddof=1) / np.sqrt(len(a)) if len(a) > 1 else 0.0
    return f"{a.mean():+7.2f} ± {se:5.2f}"


def report(groups: dict[str, dict]) -> list[str]:
    """One block per group: frames, plan turn per condition, commands, mean target."""
    lines = []
    for g in ("left", "straight", "right"):
        if g not in groups:
            continue
        rec = groups[g]
        n = len(rec["turns"]["expert"])
        tgt = np.mean(np.stack(rec["target"]), axis=0)
        cmds = ", ".join(f"{c} {m}" for c, m in rec["cmd"].most_common())
        lines.append(f"expert {g}: {n} frames; recorded commands {cmds}; mean target "
                     f"x {tgt[0]:.1f} m, y {tgt[1]:+.1f} m")
        for name in ("expert", *CONDITIONS, "unrefined"):
            lines.append(f"  {name:<16} {_mean_se(rec['turns'][name])} deg")
    return lines


def main(argv: list[str] | None = None) -> int:
    """Run the model over the frames and print the table."""
    from agents.interactionnet.agent import DEFAULT_DET_MIN_SCORE
    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.dataset import InteractionNetDataset
    from agents.interactionnet.model import InteractionNet
    from harness.collect.augment import TWIN_INDEX_OFFSET

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--checkpoint", default=str(ROOT / "agents/interactionnet/checkpoints/cpu.pt"))
    p.add_argument("--routes", nargs="*", default=None, help="route ids (default: all)")
    p.add_argument("--every", type=int, default=1)
    p.add_argument("--min-path-m", type=float, default=10.0)
    p.add_argument("--turn-deg", type=float, default=30.0)
    p.add_argument("--straight-deg", type=float, default=5.0)
    p.add_argument("--max-straight", type=int, default=200,
                   help="at most this many straight frames (evenly spaced)")
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    model, _ = load_model(args.checkpoint, InteractionNet)
    model.config = replace(model.config, det_min_score=DEFAULT_DET_MIN_SCORE)
    ds = InteractionNetDataset(args.data, model.config, require_full_future=True)
    idx = ds.index
    keep = idx["index"].astype(int) < TWIN_INDEX_OFFSET
    if args.routes:
        keep &= idx["route"].astype(str).isin([str(r) for r in args.routes])
    frames = prefilter(idx, np.flatnonzero(keep.to_numpy()), args,
                       float(ds.manifest["frames_per_second"]))
    print(f"{args.checkpoint}: {len(frames)} recorded frames of {args.data}"
          + (f", routes {' '.join(args.routes)}" if args.routes else ""))
    groups = measure(model, ds, frames, args)
    print("\n".join(report(groups)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
