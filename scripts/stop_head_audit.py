"""Does the stop head see the light's colour? Its probability on recorded frames, by hazard.

    .venv/bin/python scripts/stop_head_audit.py --data data/l6-aug [--checkpoint PT] \
        [--every 2] [--routes R ...]

Runs the checkpoint's segmentation encoder and stop head (the agent's forced stop at
probability >= ``--threshold``) on every ``--every``-th frame of an ``ib-collect``
directory and groups the frames by the recorded hazard ahead (``hazard_kind``,
``hazard_state``, ``hazard_distance``: the governing light or stop sign and its stop line's
distance) and by whether the expert stood (:func:`agents.interactionnet.light_train.
hazard_group`). Per group it prints the frames, the share labelled stop, the mean
probability and the share at or above the threshold. A head that reads the lamp fires at
red and not at green in the same place; one that reads only the junction fires at both,
and then a car that stands at a light which turns green never starts again.

A second table (:func:`lamp_pixels`, no model needed) gives how wide the lit lamp is in
the images: over every town's lights, the distance from each governed stop line's middle to
the light head (10th, 50th, 90th percentile), and the lamp's width in pixels from the stop
line in the model's input, in the recorded camera and in LAV's telephoto camera (pinhole).
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.interactionnet.checkpoint import load_model  # noqa: E402
from agents.interactionnet.dataset import InteractionNetDataset  # noqa: E402
from agents.interactionnet.light_train import hazard_group  # noqa: E402
from harness.collect.storage import HAZARD_FIELDS, ShardCache  # noqa: E402

_SCALARS = ("speed", "stop", *HAZARD_FIELDS)
"""The frame members the groups need (read without decoding the frame)."""
LAV_TELEPHOTO = (480, 40.0)
"""LAV's brake-classifier camera: image width px, FOV deg (agents spec A2)."""
LAMP_M = 0.26
"""Side of the lit lamp, m (``harness.sensors.scene``: a square of half side 0.13 m)."""


def lamp_pixels(cameras: dict[str, tuple[int, float]],
                towns: tuple[str, ...] | None = None) -> list[str]:
    """Markdown rows: stop line -> light head distance percentiles over ``towns`` (None: all)
    and the lamp's width (px) from the stop line in each of ``cameras`` (label -> image
    width px, horizontal FOV deg)."""
    import math

    from harness.world.towns import TOWN_NAMES, get_town

    d = []
    for name in towns or TOWN_NAMES:
        for tl in get_town(name).traffic_lights:
            for sl in tl.stop_lines:
                mid = (np.asarray(sl.start) + np.asarray(sl.end)) / 2.0
                d.append(float(np.hypot(*(np.asarray(tl.position[:2]) - mid))))
    q = np.percentile(d, [10, 50, 90])
    rows = [f"| stop line -> light head, m ({len(d)} stop lines) | "
            + " | ".join(f"{v:.1f}" for v in q) + " |"]
    for label, (w, fov_deg) in cameras.items():
        focal = w / 2.0 / math.tan(math.radians(fov_deg / 2.0))  # px
        rows.append(f"| lamp width in {label} ({w} px, {fov_deg:g} deg), px | "
                    + " | ".join(f"{LAMP_M * focal / v:.2f}" for v in q) + " |")
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True)
    p.add_argument("--checkpoint", default=str(ROOT / "agents/interactionnet/checkpoints/cpu.pt"))
    p.add_argument("--every", type=int, default=2)
    p.add_argument("--routes", nargs="*", default=None)
    p.add_argument("--threshold", type=float, default=0.5)
    p.add_argument("--batch", type=int, default=32)
    args = p.parse_args(argv)
    torch.set_num_threads(2)
    model, _ = load_model(args.checkpoint)
    if not hasattr(model, "stop_head"):
        print(f"{args.checkpoint}: the model has no stop head", file=sys.stderr)
        return 2
    ds = InteractionNetDataset(args.data, model.config, routes=args.routes,
                               require_full_future=False)
    groups: dict[str, list[tuple[float, float]]] = defaultdict(list)
    shards = ShardCache(ds.root)
    batch: list[tuple[np.ndarray, str, float]] = []

    def flush() -> None:
        images = torch.stack([torch.as_tensor(b[0]) for b in batch])  # (B, N_cam, 3, H, W)
        with torch.no_grad():
            _, encoded = model.segmentation(images.flatten(0, 1))
            enc = encoded.view(len(batch), images.shape[1], *encoded.shape[1:])
            prob = torch.sigmoid(model.stop_head(enc)).numpy()
        for (_, group, label), pr in zip(batch, prob):
            groups[group].append((label, float(pr)))
        batch.clear()

    for i in range(0, len(ds), max(1, args.every)):
        row = ds.index.iloc[i]
        m = shards.members(row["shard"], int(row["index"]), only=_SCALARS)
        group = hazard_group(int(m["hazard_kind"]), int(m["hazard_state"]),
                             float(m["hazard_distance"]), float(m["speed"]))
        batch.append((ds[i].images.numpy(), group, float(m["stop"])))
        if len(batch) == args.batch:
            flush()
    if batch:
        flush()
    print(f"{args.data}: {sum(len(v) for v in groups.values())} frames (every {args.every}), "
          f"{Path(args.checkpoint).name}, threshold {args.threshold:g}")
    print("| hazard ahead, stop line, expert | frames | labelled stop | mean probability "
          "| at or above the threshold |")
    print("|---|---|---|---|---|")
    for g in sorted(groups):
        a = np.array(groups[g])
        print(f"| {g} | {len(a)} | {a[:, 0].mean():.2f} | {a[:, 1].mean():.2f} "
              f"| {(a[:, 1] >= args.threshold).mean():.2f} |")
    cams = [s for s in ds.manifest["sensors"] if s["type"] == "sensor.camera.rgb"]
    print("\n| from the stop line | 10th percentile | median | 90th percentile |")
    print("|---|---|---|---|")
    fov = float(cams[0]["fov"])
    for line in lamp_pixels({"the model's input": (model.config.image_hw[1], fov),
                             "the recorded camera": (int(cams[0]["width"]), fov),
                             "LAV's telephoto camera": LAV_TELEPHOTO}):
        print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
