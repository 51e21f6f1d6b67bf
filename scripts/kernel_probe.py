"""Digests of the world, the sensors and the shipped model on fixed inputs, with the kernels.

    .venv/bin/python scripts/kernel_probe.py
    ATEN_CPU_CAPABILITY=avx2 .venv/bin/python scripts/kernel_probe.py   # another kernel set
    .venv/bin/python scripts/kernel_probe.py --kernels portable         # ib-eval's option

Prints the machine's kernel fingerprint (``harness.runner.kernels``, what every record
carries in ``extras["kernels"]``), then one digest per output: the world's actors after
``--steps`` ticks of a dense town05 scene (``benchmarks/sensors.py``'s), each sensor of the
InteractionNet rig rendered there, and each output of the shipped checkpoint on a fixed
synthetic input (``agents.interactionnet.synthetic``). Run it on two machines, or under
other kernel variables (``harness.runner.kernels.KERNEL_ENV``): a digest that differs is an
output whose floats differ, and a closed loop that reads it drives other records.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy as np  # noqa: E402

CHECKPOINT = ROOT / "agents" / "interactionnet" / "checkpoints" / "cpu.pt"


def digest(*arrays) -> str:
    """12 hex digits of SHA-256 over the arrays' dtypes, shapes and bytes."""
    h = hashlib.sha256()
    for a in arrays:
        a = np.ascontiguousarray(a)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()[:12]


def probe(vehicles: int = 100, steps: int = 40, points: int = 8000) -> dict[str, str]:
    """Name -> digest of every probed output (world, sensors, model), one core."""
    import cv2
    import torch
    from sensors import dense_world, rigs

    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.synthetic import synthetic_batch
    from harness.world.control import VehicleControl

    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    world, state = dense_world("town05", vehicles, 0)
    for _ in range(steps):
        state = world.step(VehicleControl(throttle=0.5))
    a = state.actors
    out = {"world actors": digest(a.x, a.y, a.yaw, a.speed)}
    for name, (_, data) in sorted(rigs(world)["full"].render(state).items()):
        values = [v for _, v in sorted(data.items())] if isinstance(data, dict) else data
        out[f"sensor {name}"] = digest(np.asarray(values, float))
    model, _ = load_model(CHECKPOINT)
    torch.manual_seed(0)
    batch, _ = synthetic_batch(model.config, batch_size=1, num_points=points)
    with torch.inference_mode():
        o, _ = model.eval()(batch, run_bev_seg=False)
    for name, t in (("image segmentation", o.image_seg_logits), ("stop logit", o.stop_logit),
                    ("ego plan", o.jpp.ego_plan), ("others' futures", o.jpp.others_future)):
        out[f"model {name}"] = digest(t.numpy())
    return out


def main(argv: list[str] | None = None) -> int:
    """Print the fingerprint and the digests."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--vehicles", type=int, default=100, help="background vehicles (100)")
    p.add_argument("--steps", type=int, default=40, help="world ticks before the render (40)")
    p.add_argument("--kernels", choices=("native", "portable"), default="native",
                   help="torch's kernels, as ib-eval --kernels (native)")
    args = p.parse_args(argv)
    if args.vehicles < 1 or args.steps < 0:
        p.error("--vehicles must be >= 1 and --steps >= 0")
    from harness.runner.kernels import (
        KernelMode,
        KernelModeError,
        enter_kernels,
        kernel_fingerprint,
        select_kernels,
    )

    try:
        select_kernels(KernelMode(args.kernels))
        enter_kernels(KernelMode(args.kernels))
    except KernelModeError as e:
        print(f"kernel_probe: error: {e}", file=sys.stderr)
        return 2
    digests = probe(args.vehicles, args.steps)

    print("kernels:", json.dumps(kernel_fingerprint(), sort_keys=True))
    for name, value in digests.items():
        print(f"{name:<24} {value}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
