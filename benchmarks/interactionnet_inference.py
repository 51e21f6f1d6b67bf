"""InteractionNet inference time per tick on one CPU core (batch 1, worst case).

Times the full ``InteractionNet.forward`` (segmentation of the cameras, painting, pillars,
BEV CNN, both heads, the stop head, detection decoding and joint planning & prediction) on a
synthetic scene with the real input shapes. ``det_min_score`` is set to 0 so the decoder always
keeps ``max_others`` vehicles: the worst case for the joint module. Prints the median, the
minimum (the run least disturbed by other processes) and the p90 over ``--repeats`` forwards
after a warm-up; ``--breakdown`` adds per-module figures.

    .venv/bin/python benchmarks/interactionnet_inference.py --preset cpu
"""

from __future__ import annotations

import argparse
import statistics
import time
from dataclasses import replace

import torch

from agents.interactionnet import PRESETS, InteractionNet
from agents.interactionnet.synthetic import synthetic_batch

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


def main() -> None:
    """Parse arguments, time the forward pass, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=sorted(PRESETS), default="cpu")
    parser.add_argument("--repeats", type=int, default=50)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--points", type=int, default=8000, help="LiDAR points per tick")
    parser.add_argument("--breakdown", action="store_true", help="per-module medians")
    args = parser.parse_args()
    if args.repeats < 1 or args.points < 1:
        parser.error("--repeats and --points must be >= 1")

    torch.set_num_threads(1)
    torch.manual_seed(0)
    config = replace(PRESETS[args.preset], det_min_score=0.0)  # always max_others vehicles
    model = InteractionNet(config).eval()
    batch, _ = synthetic_batch(config, batch_size=1, num_points=args.points)
    times: dict[str, list[float]] = {}
    total = []
    with torch.inference_mode():
        for _ in range(args.warmup):
            output, _ = model(batch)
        if args.breakdown:
            _instrument(model, times)
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            output, _ = model(batch)
            total.append(time.perf_counter() - t0)
    n_others = int(output.jpp.others_valid.sum())
    ms = sorted(t * 1000 for t in total)
    p90 = ms[min(len(ms) - 1, int(0.9 * len(ms)))]
    print(
        f"interactionnet preset={args.preset} threads=1 batch=1 points={args.points} "
        f"others={n_others}: median {statistics.median(ms):.1f} ms/tick, min {ms[0]:.1f}, "
        f"p90 {p90:.1f} ms ({args.repeats} forwards)"
    )
    for name, values in times.items():
        med, low = statistics.median(values) * 1000, min(values) * 1000
        print(f"  {name:13s} median {med:6.2f} ms, min {low:6.2f}")


if __name__ == "__main__":
    main()
