"""Collection and training cost: seconds and MiB per 1000 frames, seconds per training stage.

Runs the real commands as subprocesses and reads what they wrote:

1. ``ib-collect`` on ``--routes-ids`` of ``--suite`` into ``--data`` (skipped with
   ``--reuse`` when that collection is complete: its manifest already holds the timings);
2. ``ib-train --stage S --preset P --epochs 1`` for each stage in order (the JPP and joint
   stages start from the previous stage's weights), each timed as a whole; the per-epoch
   wall time and step count come from the checkpoint's history.

Prints one line per figure; ``--write-docs`` also rewrites the ``collect_train`` section of
``docs/performance.md``.

    .venv/bin/python benchmarks/collect_train.py --suite training --route-ids 0 7 \
        --data data/bench-collect --write-docs
"""

from __future__ import annotations

import argparse
import re
import shlex
import subprocess
import sys
import time
from pathlib import Path

import torch

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
DOCS = REPO / "docs" / "performance.md"
BEGIN, END = "<!-- collect_train:begin -->", "<!-- collect_train:end -->"


def _run(cmd: list[str]) -> float:
    """Run ``cmd``; return its wall time, s (exit on failure)."""
    t0 = time.perf_counter()
    done = subprocess.run(cmd, cwd=REPO)
    if done.returncode != 0:
        sys.exit(f"{shlex.join(cmd)} exited with {done.returncode}")
    return time.perf_counter() - t0


def main() -> None:
    """Collect, train each stage, print (and optionally write) the figures."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--suite", default="training")
    p.add_argument("--route-ids", nargs="+", default=["0", "7"])
    p.add_argument("--data", default="data/bench-collect")
    p.add_argument("--preset", default="cpu")
    p.add_argument("--batch-size", type=int, default=8)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--reuse", action="store_true", help="keep a complete --data collection")
    p.add_argument("--write-docs", action="store_true")
    args = p.parse_args()
    from harness.collect.storage import read_manifest

    data = REPO / args.data
    collect = [str(BIN / "ib-collect"), "--suite", args.suite, "--route-ids", *args.route_ids,
               "--out", args.data, "--quiet"]
    if not (args.reuse and (data / "manifest.json").exists()):
        _run(collect)
    m = read_manifest(data)
    routes = [m["routes"][r] for r in args.route_ids]
    frames = sum(r["frames"] for r in routes)
    wall = sum(r["wall_s"] for r in routes)
    size = sum(r["bytes"] for r in routes)
    lines = [
        f"- Collection (`ib-collect {shlex.join(collect[1:])}`, 1 worker, expert): "
        f"{frames} frames of {len(routes)} routes in {wall:.0f} s: "
        f"**{wall / frames * 1000:.0f} s per 1000 frames**, "
        f"**{size / frames * 1000 / 2**20:.0f} MiB per 1000 frames** "
        f"({size / 2**20:.0f} MiB, code {m['code_version']}).",
    ]
    out = Path("runs") / "bench-train"  # relative to REPO (the commands run there)
    prev = None
    for stage in ("perception", "jpp", "joint"):
        cmd = [str(BIN / "ib-train"), "--stage", stage, "--data", args.data, "--preset",
               args.preset, "--epochs", "1", "--batch-size", str(args.batch_size),
               "--threads", str(args.threads), "--out", str(out), "--quiet"]
        if prev is not None:
            cmd += ["--init", str(out / f"{prev}.pt")]
        total = _run(cmd)
        hist = torch.load(REPO / out / f"{stage}.pt", weights_only=True)["history"][-1]
        steps = hist["step"]  # each command starts counting at 0 (--init keeps no step)
        shown = shlex.join(cmd).replace(str(BIN) + "/", "")
        lines.append(f"- Training stage `{stage}` (`{shown}`): 1 epoch = {steps} steps of batch "
                     f"{args.batch_size} in {hist['wall_s']:.0f} s "
                     f"(**{hist['wall_s'] / max(steps * args.batch_size, 1) * 1000:.0f} s per "
                     f"1000 samples**, train loss {_loss(hist, stage):.3f}); whole command "
                     f"{total:.0f} s.")
        prev = stage
    text = "\n".join(lines)
    print(text)
    if args.write_docs:
        doc = DOCS.read_text(encoding="utf-8")
        body = (f"{BEGIN}\nMeasured by `.venv/bin/python benchmarks/collect_train.py "
                f"{' '.join(sys.argv[1:])}` ({args.threads} torch thread(s), shared 2-core "
                f"machine):\n\n{text}\n{END}")
        if BEGIN in doc:
            doc = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: body, doc,
                         flags=re.S)
        else:
            doc = doc.rstrip("\n") + "\n\n## Data collection and training\n" + body + "\n"
        DOCS.write_text(doc, encoding="utf-8")


def _loss(hist: dict, stage: str) -> float:
    key = {"perception": "perception", "jpp": "jpp", "joint": "total"}[stage]
    return float(hist["train"][key])


if __name__ == "__main__":
    main()
