"""InteractionNet inference time per tick on one CPU core (batch 1, worst case).

Times the full ``InteractionNet.forward`` (segmentation of the cameras, painting, pillars,
BEV CNN, both heads, the stop head, detection decoding and joint planning & prediction) on a
synthetic scene with the real input shapes. ``det_min_score`` is set to 0 so the decoder always
keeps ``max_others`` vehicles: the worst case for the joint module. Prints, over ``--repeats``
forwards after a warm-up, the median CPU time of the process (on a shared machine, what one
core spends on a tick, without the waits for a core), and the wall-clock median, minimum and
p90 with the load average they were taken at. ``--breakdown`` adds per-module wall times;
``--write-docs`` records the line, with its command, between the markers of
``docs/interactionnet.md``. ``--no-bev-seg`` skips the BEV map, which driving does not use.

    .venv/bin/python benchmarks/interactionnet_inference.py --preset cpu --write-docs
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import torch

from agents.interactionnet import PRESETS, InteractionNet
from agents.interactionnet.config import with_sweeps
from agents.interactionnet.synthetic import synthetic_batch

DOCS = Path(__file__).resolve().parents[1] / "docs" / "interactionnet.md"
BEGIN, END = "<!-- interactionnet-inference:begin -->", "<!-- interactionnet-inference:end -->"
_MODULES = ("segmentation", "painter", "pillars", "backbone", "det_head", "bev_head", "jpp")


def _instrument(model: InteractionNet, times: dict[str, list[float]]) -> None:
    """Wrap each top-level module's forward to record its wall time (s)."""
    for name in _MODULES:
        module = getattr(model, name)
        inner = module.forward

        def timed(*args, _inner=inner, _name=name, **kwargs):  # type: ignore[no-untyped-def]
            t0 = time.perf_counter()
            out = _inner(*args, **kwargs)
            times.setdefault(_name, []).append(time.perf_counter() - t0)
            return out

        module.forward = timed


def write_docs(tag: str, line: str, command: str) -> None:
    """Replace the line starting with ``tag`` between the markers of docs/interactionnet.md."""
    text = DOCS.read_text()
    if BEGIN not in text or END not in text:
        raise SystemExit(f"{DOCS}: markers {BEGIN} / {END} missing; add them and re-run")
    head, rest = text.split(BEGIN, 1)
    body, tail = rest.split(END, 1)
    lines = [ln for ln in body.strip().splitlines() if ln and not ln.startswith(tag)]
    lines.append(f"{tag} {line.split(': ', 1)[1]} (`{command}`)")
    DOCS.write_text(head + BEGIN + "\n" + "\n".join(sorted(lines)) + "\n" + END + tail)


def main() -> None:
    """Parse arguments, time the forward pass, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=sorted(PRESETS), default="cpu")
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--points", type=int, default=8000, help="LiDAR points per tick")
    parser.add_argument("--lidar-sweeps", type=int, default=1,
                        help="LiDAR time slices (an option; the paper and presets read 1)")
    parser.add_argument("--breakdown", action="store_true", help="per-module medians")
    parser.add_argument("--write-docs", action="store_true", help="record in the docs")
    parser.add_argument(
        "--no-bev-seg", action="store_true", help="skip the BEV map, as a driving agent may"
    )
    args = parser.parse_args()
    if args.repeats < 1 or args.points < 1 or not 1 <= args.lidar_sweeps <= 8:
        parser.error("--repeats and --points must be >= 1, --lidar-sweeps in 1..8")

    torch.set_num_threads(1)
    torch.manual_seed(0)
    config = replace(with_sweeps(PRESETS[args.preset], args.lidar_sweeps),
                     det_min_score=0.0)  # always max_others vehicles
    model = InteractionNet(config).eval()
    batch, _ = synthetic_batch(config, batch_size=1, num_points=args.points)
    times: dict[str, list[float]] = {}
    total: list[float] = []
    cpu: list[float] = []  # CPU seconds of this process: what waiting for a core does not add
    with torch.inference_mode():
        for _ in range(args.warmup):
            output, _ = model(batch, run_bev_seg=not args.no_bev_seg)
        if args.breakdown:
            _instrument(model, times)
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            output, _ = model(batch, run_bev_seg=not args.no_bev_seg)
            total.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
    n_others = int(output.jpp.others_valid.sum())
    ms = sorted(t * 1000 for t in total)
    p90 = ms[min(len(ms) - 1, int(0.9 * len(ms)))]
    params = sum(p.numel() for p in model.parameters()) / 1e6
    cpu_ms = statistics.median(cpu) * 1000
    load = os.getloadavg()[0]
    line = (
        f"points={args.points} others={n_others}: params {params:.2f} M, "
        f"CPU time median {cpu_ms:.1f} ms/tick; wall median {statistics.median(ms):.1f}, "
        f"min {ms[0]:.1f}, p90 {p90:.1f} ms ({args.repeats} forwards, load average {load:.1f})"
    )
    print(f"interactionnet preset={args.preset} threads=1 batch=1 {line}")
    if args.write_docs:
        argv = [a for a in sys.argv[1:] if a not in ("--write-docs", "--breakdown")]
        sweeps = f" in {args.lidar_sweeps} LiDAR slices" if args.lidar_sweeps > 1 else ""
        tag = f"- `{args.preset}`, {args.points} points{sweeps}" + (
            ", no BEV map:" if args.no_bev_seg else ":"
        )
        write_docs(tag, line, " ".join([".venv/bin/python", sys.argv[0], *argv]))
    for name, values in times.items():
        med, low = statistics.median(values) * 1000, min(values) * 1000
        print(f"  {name:13s} median {med:6.2f} ms, min {low:6.2f}")


if __name__ == "__main__":
    main()
