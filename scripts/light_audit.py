"""Score the telephoto light classifier on a collection: by hazard group and by approach.

    .venv/bin/python scripts/light_audit.py --data data/tel-hold [--checkpoint PT]

Prints the classifier's table of :func:`agents.interactionnet.light_train.score_table` (the
groups of ``scripts/stop_head_audit.py``), then one row per *approach*: a run of consecutive
positive frames (:func:`agents.interactionnet.light.light_label` = 1) of one route, the
frames the car waits at or drives up to one red or yellow light. Per approach: the route, its
town, weather and daytime, its frames, the frames (at 4 Hz) before the first one at or above
the threshold ("never" if none) and the mean probability. A controller that forces a stop
needs the classifier to fire early in each approach, which the per-frame recall hides.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.interactionnet.light import load_light  # noqa: E402
from agents.interactionnet.light_train import predict, read_frames, score_table  # noqa: E402
from harness.collect.storage import read_index, read_manifest  # noqa: E402


def approaches(routes: list[str], label: np.ndarray) -> list[tuple[str, int, int]]:
    """(route, first, last) frame positions of each run of consecutive positive frames."""
    runs: list[tuple[str, int, int]] = []
    for i, (route, lab) in enumerate(zip(routes, label)):
        if lab != 1.0:
            continue
        if runs and runs[-1][0] == route and runs[-1][2] == i - 1:
            runs[-1] = (route, runs[-1][1], i)
        else:
            runs.append((route, i, i))
    return runs


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="an ib-collect --telephoto directory")
    p.add_argument("--checkpoint", default=str(ROOT / "agents/interactionnet/checkpoints/light.pt"))
    p.add_argument("--threshold", type=float, default=0.5)
    args = p.parse_args(argv)
    torch.set_num_threads(2)
    model, _ = load_light(Path(args.checkpoint))
    try:
        frames = read_frames([args.data])
    except ValueError as e:
        print(f"light_audit: {e}", file=sys.stderr)
        return 2
    prob = predict(model, frames)
    print(f"{args.data}: {len(prob)} frames, {Path(args.checkpoint).name}, "
          f"threshold {args.threshold:g}")
    print("\n".join(score_table(frames, prob, args.threshold)))
    routes = read_index(Path(args.data))["route"].astype(str).tolist()
    meta = read_manifest(Path(args.data))["routes"]
    runs = approaches(routes, frames.label)
    print("\n| route | town, weather, daytime | frames | frames to the first fire "
          "| mean probability |")
    print("|---|---|---|---|---|")
    fired = 0
    for route, a, b in runs:
        hit = np.flatnonzero(prob[a:b + 1] >= args.threshold)
        fired += bool(hit.size)
        m = meta.get(route, {})
        print(f"| {route} | {m.get('town')}, {m.get('weather')}, {m.get('daytime')} "
              f"| {b - a + 1} | {hit[0] if hit.size else 'never'} "
              f"| {prob[a:b + 1].mean():.2f} |")
    print(f"\n{fired} of {len(runs)} approaches have a frame at or above {args.threshold:g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
