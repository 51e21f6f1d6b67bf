"""What the telephoto traffic-light classifier adds to a tick: its camera and its forward.

Scene: the dense scene of ``benchmarks/sensors.py`` (``--town`` town05, 100 vehicles). Each
round times, back to back on one core: the three 320x160 RGB cameras of the InteractionNet
rig, the 480x288 telephoto camera alone, and the shipped classifier's forward (batch 1,
``agents/interactionnet/checkpoints/light.pt`` or ``--checkpoint``) on that image. Prints the
medians and the ratio telephoto / three cameras, measured in the same rounds.

    .venv/bin/python benchmarks/light_classifier.py [--rounds 40]
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

from sensors import dense_world  # noqa: E402

from agents.interactionnet.light import light_input, load_light  # noqa: E402
from harness.sensors import SensorRig, default_interactionnet_sensors  # noqa: E402
from harness.sensors.specs import TELEPHOTO_ID, telephoto_camera  # noqa: E402
from harness.world.control import VehicleControl  # noqa: E402


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--town", default="town05")
    p.add_argument("--vehicles", type=int, default=100)
    p.add_argument("--rounds", type=int, default=40)
    p.add_argument("--checkpoint", default=str(ROOT / "agents/interactionnet/checkpoints/light.pt"))
    args = p.parse_args()
    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    model, _ = load_light(Path(args.checkpoint))
    world, state = dense_world(args.town, args.vehicles, 0)
    cams = [d for d in default_interactionnet_sensors() if d["type"] == "sensor.camera.rgb"]
    env = (world.map, "Clear", "Noon", 0)
    rigs = {"three": SensorRig(cams, *env), "tel": SensorRig([telephoto_camera()], *env)}
    for r in rigs.values():
        r.render(state)  # warm-up: per-town caches
    times: dict[str, list[float]] = {"three": [], "tel": [], "forward": []}
    for _ in range(args.rounds):
        state = world.step(VehicleControl(throttle=0.3))
        image = None
        for name, rig in rigs.items():
            rig.reset()
            t0 = time.perf_counter()
            data = rig.render(state)
            times[name].append((time.perf_counter() - t0) * 1e3)
            if name == "tel":
                image = np.asarray(data[TELEPHOTO_ID][1])
        t0 = time.perf_counter()
        with torch.inference_mode():
            model(light_input(image, model.config)[None])
        times["forward"].append((time.perf_counter() - t0) * 1e3)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.town}, {args.rounds} rounds, one core, medians (load average "
          f"{os.getloadavg()[0]:.1f}):")
    print(f"  three RGB cameras 320x160: {med['three']:.1f} ms")
    print(f"  telephoto camera 480x288:  {med['tel']:.1f} ms "
          f"({med['tel'] / med['three']:.2f} x the three cameras)")
    print(f"  light classifier forward:  {med['forward']:.2f} ms")


if __name__ == "__main__":
    main()
