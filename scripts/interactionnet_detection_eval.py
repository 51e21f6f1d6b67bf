"""Precision and recall of InteractionNet's detections against recorded ground truth.

    .venv/bin/python scripts/interactionnet_detection_eval.py --data data/perf-training \
        [--checkpoint PT] [--every 4] [--match-m 2.0]

Runs the perception part of the model (the shipped checkpoint, or ``--checkpoint``) on
every ``--every``-th frame of an ``ib-collect`` directory and matches its detections to
the recorded boxes of the same class, greedily by score, within ``--match-m`` metres of
centre distance (nuScenes-style matching; one box matches at most one detection). Prints,
per class and per score floor, precision, recall and false positives per frame, over the
whole grid and in the ego's path (0 <= x <= 40 m, |y| <= 3 m), the median yaw error of
matched vehicles (modulo pi: the box's axis) and the share of them whose heading is flipped
(more than pi/2 off: the forecaster then drives the car backwards), over all of them and
in the path. Use it on routes the model was not trained on: the agent's confidence floors
were read off this table.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FLOORS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6)


def match(det_xy: np.ndarray, det_score: np.ndarray, gt_xy: np.ndarray, radius: float
          ) -> np.ndarray:
    """(D,) index of the ground-truth box each detection matches, or -1 (greedy by score)."""
    out = np.full(len(det_xy), -1)
    used = np.zeros(len(gt_xy), bool)
    for i in np.argsort(-det_score):
        if len(gt_xy) == 0:
            break
        d = np.linalg.norm(gt_xy - det_xy[i], axis=1)
        d[used] = np.inf
        j = int(np.argmin(d))
        if d[j] <= radius:
            out[i], used[j] = j, True
    return out


def in_path(xy: np.ndarray) -> np.ndarray:
    """(N,) bool: inside the ego's corridor ahead."""
    return (xy[:, 0] >= 0) & (xy[:, 0] <= 40) & (np.abs(xy[:, 1]) <= 3)


def heading_error(det_yaw: np.ndarray, gt_yaw: np.ndarray) -> np.ndarray:
    """|det - gt| wrapped to [0, pi] (rad); above pi / 2 the heading is flipped."""
    return np.abs((det_yaw - gt_yaw + np.pi) % (2 * np.pi) - np.pi)


def main(argv: list[str] | None = None) -> int:
    """Evaluate and print the table."""
    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.config import DetClass
    from agents.interactionnet.dataset import InteractionNetDataset, collate
    from agents.interactionnet.heads import decode_detections
    from agents.interactionnet.model import InteractionNet

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--checkpoint",
                   default=str(ROOT / "agents/interactionnet/checkpoints/cpu.pt"))
    p.add_argument("--every", type=int, default=4)
    p.add_argument("--match-m", type=float, default=2.0)
    args = p.parse_args(argv)
    torch.set_num_threads(1)
    model, _ = load_model(args.checkpoint, InteractionNet)
    cfg = model.config
    low = replace(cfg, det_min_score=min(FLOORS))  # decode down to the lowest floor
    ds = InteractionNetDataset(args.data, cfg, require_full_future=False)
    stats = {c: {f: np.zeros(5) for f in FLOORS} for c in DetClass}  # tp fp gt fp_path gt_path
    yaw_err: list[float] = []  # heading errors of matched vehicles, rad in [0, pi]
    yaw_in_path: list[bool] = []  # whether each of them is in the ego's path
    frames = range(0, len(ds), args.every)
    with torch.no_grad():
        for i in frames:
            batch, targets = collate([ds[i]], ds.projections)
            out, _ = model(batch, run_jpp=False, run_bev_seg=False)
            det = decode_detections(out.detection_maps, low)
            boxes = det.boxes[0].numpy()
            scores, classes, valid = det.scores[0].numpy(), det.classes[0].numpy(), \
                det.valid[0].numpy()
            gt = targets.boxes[0][targets.box_valid[0]].numpy()
            gt_cls = targets.box_classes[0][targets.box_valid[0]].numpy()
            for c in DetClass:
                g = gt[gt_cls == c]
                for f in FLOORS:
                    k = valid & (classes == c) & (scores >= f)
                    m = match(boxes[k, :2], scores[k], g[:, :2], args.match_m)
                    tp = m >= 0
                    s = stats[c][f]
                    s += [tp.sum(), (~tp).sum(), len(g), (~tp & in_path(boxes[k, :2])).sum(),
                          in_path(g[:, :2]).sum()]
                    if c is DetClass.VEHICLE and f == 0.3:
                        yaw_err.extend(heading_error(boxes[k][tp, 2], g[m[tp], 2]).tolist())
                        yaw_in_path.extend(in_path(g[m[tp], :2]).tolist())
    n = len(frames)
    print(f"{args.data}: {n} frames, checkpoint {args.checkpoint}, match {args.match_m} m")
    print("class       floor  precision  recall  FP/frame  FP-in-path/frame  GT-in-path/frame")
    for c in DetClass:
        for f in FLOORS:
            tp, fp, g, fpp, gp = stats[c][f]
            prec = tp / max(tp + fp, 1)
            rec = tp / max(g, 1)
            print(f"{c.name.lower():<11} {f:>5.1f}  {prec:>9.3f}  {rec:>6.3f}  {fp / n:>8.2f}"
                  f"  {fpp / n:>16.3f}  {gp / n:>16.3f}")
    if yaw_err:
        err = np.array(yaw_err)
        axis = np.minimum(err, np.pi - err)  # box yaw mod pi
        print(f"vehicle yaw error (matched, floor 0.3, mod pi): median "
              f"{np.median(axis):.3f} rad, p90 {np.percentile(axis, 90):.3f} rad")
        for where, sel in (("all", np.ones(err.size, bool)), ("in path", np.array(yaw_in_path))):
            flips = err[sel] > np.pi / 2
            share = 100 * flips.mean() if flips.size else 0.0
            print(f"vehicle heading flipped (matched, floor 0.3, > pi/2 off), {where}: "
                  f"{flips.sum()} of {flips.size} ({share:.1f} %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
