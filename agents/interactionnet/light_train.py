"""Train and score the telephoto traffic-light classifier (:mod:`.light`).

    python -m agents.interactionnet.light_train --data data/tel-train --val data/tel-hold \
        --out agents/interactionnet/checkpoints/light.pt [--epochs 6] [--every 1]

Both directories are ``ib-collect --telephoto`` collections. Each frame gives the telephoto
image (the ``rgb`` image of the ``tel_rgb`` sensor) and the recorded hazard ahead, whose
:func:`~.light.light_label` is the target. Training: Adam at 1e-3 (halved at the half-way
epoch), batch 64, BCE with the positives weighted by the negative / positive ratio (at most
10), a random brightness gain in [0.7, 1.3] as the only augmentation; at the end the
BatchNorm statistics are re-estimated with the final weights. ``--val`` is scored
after every epoch; the printed table groups its frames as ``scripts/stop_head_audit.py``
does (:func:`hazard_group`), so the two are read side by side.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from harness.collect.storage import HAZARD_FIELDS, ShardCache, read_index, read_manifest
from harness.sensors.specs import TELEPHOTO_ID
from harness.world.layout import LightState

from .light import STOP_LINE_M, LightClassifier, LightConfig, light_input, light_label, save_light

STAND_MPS = 0.5
"""The expert stands below this speed, m/s."""
_SCALARS = ("speed", *HAZARD_FIELDS)


def hazard_group(kind: int, state: int, distance: float, speed: float) -> str:
    """The group of one frame by its recorded hazard, e.g. ``light red, near, standing``
    ("near": the stop line 0 to :data:`~.light.STOP_LINE_M` ahead, the label's range)."""
    motion = "standing" if speed < STAND_MPS else "moving"
    if kind == 0 or not np.isfinite(distance):
        return f"none, {motion}"
    where = "near" if 0.0 <= distance <= STOP_LINE_M else "far"
    what = "stop sign" if kind == 2 else f"light {LightState(state).name.lower()}"
    return f"{what}, {where}, {motion}"


@dataclass
class LightFrames:
    """Frames of one or more collections, kept as JPEG bytes.

    Attributes:
        jpeg: per frame the telephoto image's JPEG bytes (1-D uint8 arrays).
        label: (N,) float targets (NaN: left out of the loss).
        group: per frame :func:`hazard_group`.
    """

    jpeg: list[np.ndarray]
    label: np.ndarray
    group: list[str]


def read_frames(roots: list[str], every: int = 1) -> LightFrames:
    """Every ``every``-th frame of the collections ``roots``.

    Raises:
        ValueError: a collection has no telephoto camera (collect with ``--telephoto``).
    """
    jpeg, label, group = [], [], []
    for root in roots:
        rgb = [s["id"] for s in read_manifest(Path(root))["sensors"]
               if s["type"] == "sensor.camera.rgb"]
        if TELEPHOTO_ID not in rgb:
            raise ValueError(f"{root}: no {TELEPHOTO_ID} camera recorded; collect with "
                             "ib-collect --telephoto")
        key = f"rgb{rgb.index(TELEPHOTO_ID)}"
        shards = ShardCache(Path(root))
        index = read_index(Path(root))
        for i in range(0, len(index), max(1, every)):
            row = index.iloc[i]
            m = shards.members(row["shard"], int(row["index"]), only=(key, *_SCALARS))
            kind, state = int(m["hazard_kind"]), int(m["hazard_state"])
            dist = float(m["hazard_distance"])
            jpeg.append(np.asarray(m[key]))
            label.append(light_label(kind, state, dist))
            group.append(hazard_group(kind, state, dist, float(m["speed"])))
        shards.close()
    return LightFrames(jpeg, np.array(label, np.float32), group)


def _batch(frames: LightFrames, ids: np.ndarray, config: LightConfig,
           rng: np.random.Generator | None) -> torch.Tensor:
    imgs = [light_input(cv2.imdecode(frames.jpeg[i], cv2.IMREAD_COLOR), config) for i in ids]
    x = torch.stack(imgs)  # (B, 3, rows, W)
    if rng is not None:
        gain = torch.from_numpy(rng.uniform(0.7, 1.3, (len(ids), 1, 1, 1)).astype(np.float32))
        x = (x * gain).clamp(0.0, 1.0)
    return x


def predict(model: LightClassifier, frames: LightFrames, batch: int = 64) -> np.ndarray:
    """(N,) probabilities of ``frames``."""
    model.eval()
    out = []
    with torch.no_grad():
        for s in range(0, len(frames.jpeg), batch):
            ids = np.arange(s, min(s + batch, len(frames.jpeg)))
            out.append(torch.sigmoid(model(_batch(frames, ids, model.config, None))).numpy())
    return np.concatenate(out) if out else np.zeros(0, np.float32)


def score_table(frames: LightFrames, prob: np.ndarray, threshold: float = 0.5) -> list[str]:
    """Markdown rows: per hazard group the frames, the share labelled positive, the mean
    probability and the share at or above ``threshold``; then recall and precision over
    the labelled frames."""
    by: dict[str, list[int]] = defaultdict(list)
    for i, g in enumerate(frames.group):
        by[g].append(i)
    rows = ["| hazard ahead, stop line, expert | frames | labelled stop | mean probability "
            "| at or above the threshold |", "|---|---|---|---|---|"]
    for g in sorted(by):
        ids = np.array(by[g])
        lab = frames.label[ids]
        rows.append(f"| {g} | {len(ids)} | {np.nan_to_num(lab).mean():.2f} "
                    f"| {prob[ids].mean():.2f} | {(prob[ids] >= threshold).mean():.2f} |")
    lab = frames.label
    known = ~np.isnan(lab)
    pos, fire = (lab == 1.0) & known, prob >= threshold
    recall = (fire & pos).sum() / max(1, pos.sum())
    precision = (fire & pos).sum() / max(1, (fire & known).sum())
    rows.append(f"\nrecall {recall:.3f} ({int((fire & pos).sum())}/{int(pos.sum())}), "
                f"precision {precision:.3f} over {int(known.sum())} labelled frames, "
                f"threshold {threshold:g}")
    return rows


def train(frames: LightFrames, config: LightConfig, epochs: int, seed: int = 0,
          batch: int = 64, log=print, val: LightFrames | None = None) -> LightClassifier:
    """A classifier trained on the labelled ``frames`` (NaN labels left out)."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    model = LightClassifier(config)
    ids = np.flatnonzero(~np.isnan(frames.label))
    pos = float((frames.label[ids] == 1.0).sum())
    weight = torch.tensor(min(10.0, (len(ids) - pos) / max(pos, 1.0)))
    loss_fn = nn.BCEWithLogitsLoss(pos_weight=weight)
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=max(1, epochs // 2), gamma=0.5)
    for epoch in range(epochs):
        model.train()
        t0, total, n = time.perf_counter(), 0.0, 0
        order = rng.permutation(ids)
        for s in range(0, len(order), batch):
            b = order[s:s + batch]
            x = _batch(frames, b, config, rng)
            y = torch.from_numpy(frames.label[b])
            loss = loss_fn(model(x), y)
            opt.zero_grad()
            loss.backward()
            opt.step()
            total, n = total + loss.item() * len(b), n + len(b)
        sched.step()
        msg = f"epoch {epoch + 1}/{epochs}: loss {total / max(n, 1):.4f}, " \
              f"{time.perf_counter() - t0:.0f} s"
        if val is not None:
            msg += ", val " + score_table(val, predict(model, val))[-1].strip()
        log(msg)
    _recalibrate(model, frames, rng.permutation(ids), batch)
    return model.eval()


def _recalibrate(model: LightClassifier, frames: LightFrames, ids: np.ndarray, batch: int,
                 batches: int = 20) -> None:
    """Re-estimate the BatchNorm statistics with the final weights (a plain average over
    ``batches`` batches): the running averages of training lag the weights, which shows
    when there are few steps."""
    norms = [m for m in model.modules() if isinstance(m, nn.BatchNorm2d)]
    for m in norms:
        m.reset_running_stats()
        m.momentum = None  # cumulative average
    model.train()
    with torch.no_grad():
        for s in range(0, min(len(ids), batches * batch), batch):
            model(_batch(frames, ids[s:s + batch], model.config, None))
    for m in norms:
        m.momentum = 0.1


def write_card(pt: Path, card: dict, data: list[str], val: list[str], command: str) -> Path:
    """Write ``<pt>.json`` beside the checkpoint: its size and SHA-256, the classifier's
    config, the training card, and the data manifest (suite, training routes, the routes it
    was scored on, the collections' code versions). Returns the card's path."""
    import dataclasses
    import hashlib
    import json

    from harness.collect.storage import read_manifest

    from .light import load_light

    model, _ = load_light(pt)
    mans = [read_manifest(Path(d)) for d in data]
    vals = [read_manifest(Path(d)) for d in val]
    suites = sorted({m["suite"] for m in mans + vals})
    out = {
        "file": pt.name, "bytes": pt.stat().st_size,
        "sha256": hashlib.sha256(pt.read_bytes()).hexdigest(),
        "config": json.loads(json.dumps(dataclasses.asdict(model.config))), "train": card,
        "manifest": {
            "suite": suites[0] if len(suites) == 1 else suites, "data_dir": data,
            "train_routes": sorted({r for m in mans for r in m["routes"]}, key=str),
            "val_routes": [],  # nothing was chosen by a score: epochs and threshold are fixed
            "scored_on": {"data_dir": val,
                          "routes": sorted({r for m in vals for r in m["routes"]}, key=str)},
            "code_version": sorted({m["code_version"] for m in mans + vals}),
            "frames": sum(int(m["counts"]["frames"]) for m in mans)},
        "commands": [command],
    }
    path = pt.with_suffix(".json")
    path.write_text(json.dumps(out, indent=2) + "\n", encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description="Train the telephoto traffic-light classifier.")
    p.add_argument("--data", nargs="+", required=True, help="ib-collect --telephoto dirs")
    p.add_argument("--val", nargs="*", default=[], help="held-out collections to score")
    p.add_argument("--out", required=True, help="the checkpoint to write (.pt)")
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--every", type=int, default=1, help="use every N-th frame")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    args = p.parse_args(argv)
    torch.set_num_threads(args.threads)
    try:
        frames = read_frames(args.data, args.every)
        val = read_frames(args.val, 1) if args.val else None
    except (ValueError, OSError) as e:
        print(f"light_train: {e}", file=sys.stderr)
        return 2
    known = ~np.isnan(frames.label)
    print(f"{len(frames.jpeg)} frames, {int((frames.label == 1).sum())} positive, "
          f"{int((~known).sum())} left out")
    t0 = time.perf_counter()
    model = train(frames, LightConfig(), args.epochs, args.seed, val=val)
    card = {"data": args.data, "val": args.val, "epochs": args.epochs, "every": args.every,
            "seed": args.seed, "train_s": round(time.perf_counter() - t0, 1),
            "frames": len(frames.jpeg), "positives": int((frames.label == 1).sum())}
    if val is not None:
        table = score_table(val, predict(model, val))
        card["val_score"] = table[-1].strip()
        print("\n".join(table))
    save_light(Path(args.out), model, card)
    command = "python -m agents.interactionnet.light_train " + " ".join(
        sys.argv[1:] if argv is None else argv)
    side = write_card(Path(args.out), card, args.data, args.val, command)
    print(f"wrote {args.out} ({math.ceil(Path(args.out).stat().st_size / 1024)} KiB) and {side}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
