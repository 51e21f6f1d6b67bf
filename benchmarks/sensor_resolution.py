"""What smaller sensors would save: the agent's cameras and LiDAR at lower resolutions.

The shipped ``cpu`` model reads each camera at 64 x 48 px (``image_hw``, resized from the
declared 320 x 160 with ``cv2.INTER_AREA``) and at most 8,000 LiDAR points on its BEV grid, so
the rig renders far more than the model reads. This measures, in the dense scene of
``benchmarks/sensors.py`` (town05, up to 100 vehicles), what the 3 RGB cameras cost at each
``--camera-sizes`` and what the 64-channel LiDAR costs at each ``--lidar-rates``
(points per second). All variants are timed in each round, back to back, on one core, so
machine load hits them alike. Beside each camera size it prints how far the model's input moves:
the mean absolute difference, in 8-bit levels, of the 64 x 48 image resized from it against the
one resized from the first size; beside each LiDAR rate, the returns on the ``cpu`` BEV grid
(the model keeps at most 8,000). It changes nothing in the agent: it is a cost probe.
Writes its table to docs/performance.md between its markers (``--no-write`` to skip).

    .venv/bin/python benchmarks/sensor_resolution.py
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_section import command_line, publish  # noqa: E402
from sensors import dense_world  # noqa: E402

from agents.interactionnet.config import CPU  # noqa: E402
from harness.sensors import SensorRig, default_interactionnet_sensors  # noqa: E402
from harness.world.control import VehicleControl  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- sensor_resolution:begin -->", "<!-- sensor_resolution:end -->"


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"camera size '{text}' is not WIDTHxHEIGHT") from None
    if w < 8 or h < 8:
        raise argparse.ArgumentTypeError(f"camera size '{text}' is below 8 x 8 px")
    return w, h


def model_view(img: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 -> the (48, 64, 3) float32 image the ``cpu`` model reads (agent.py)."""
    h, w = CPU.image_hw
    return cv2.resize(img, (w, h), interpolation=cv2.INTER_AREA).astype(np.float32)


def on_grid(points: np.ndarray) -> int:
    """LiDAR returns (sensor frame, mount at x = y = 0) inside the ``cpu`` BEV grid."""
    (x0, x1), (y0, y1) = CPU.x_range, CPU.y_range
    x, y = points[:, 0], points[:, 1]
    return int(((x >= x0) & (x < x1) & (y >= y0) & (y < y1)).sum())


def main(argv: list[str] | None = None) -> int:
    """Time the variants, print the table, record it."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--camera-sizes", type=_size, nargs="+",
                   default=[(320, 160), (160, 80), (128, 64)], help="WIDTHxHEIGHT, first = base")
    p.add_argument("--lidar-rates", type=float, nargs="+", default=[600000, 300000, 150000],
                   help="LiDAR points per second, first = base")
    p.add_argument("--rounds", type=int, default=30)
    p.add_argument("--vehicles", type=int, default=100)
    p.add_argument("--out", type=Path, default=DOC, help="docs file to write the section to")
    p.add_argument("--no-write", action="store_true")
    args = p.parse_args(argv)
    if args.rounds < 1 or min(args.lidar_rates) <= 0:
        p.error("--rounds must be >= 1 and --lidar-rates > 0")
    cv2.setNumThreads(1)
    world, state = dense_world("town05", args.vehicles, 0)
    decls = default_interactionnet_sensors()
    cams, lidar = decls[:3], decls[3]
    look = (world.map, "Clear", "Noon", 0)
    cam_rigs = {s: SensorRig([dict(d, width=s[0], height=s[1]) for d in cams], *look)
                for s in args.camera_sizes}
    lidar_rigs = {r: SensorRig([dict(lidar, points_per_second=r)], *look)
                  for r in args.lidar_rates}
    rigs = [*cam_rigs.values(), *lidar_rigs.values()]
    for rig in rigs:  # warm-up: per-town caches, ground raster window
        rig.render(state)
    ms: dict[object, list[float]] = {k: [] for k in [*cam_rigs, *lidar_rigs]}
    diff: dict[tuple[int, int], list[float]] = {s: [] for s in cam_rigs}
    grid: dict[float, list[int]] = {r: [] for r in lidar_rigs}
    control = VehicleControl(throttle=0.3)
    for _ in range(args.rounds):
        state = world.step(control)
        views = {}
        for key, rig in [*cam_rigs.items(), *lidar_rigs.items()]:
            rig.reset()
            t0 = time.perf_counter()
            out = rig.render(state)
            ms[key].append((time.perf_counter() - t0) * 1e3)
            if key in cam_rigs:
                views[key] = [model_view(np.asarray(out[d["id"]][1])) for d in cams]
            else:
                grid[key].append(on_grid(np.asarray(out[lidar["id"]][1])))
        base = views[args.camera_sizes[0]]
        for s, v in views.items():
            diff[s].append(float(np.mean([np.abs(a - b).mean() for a, b in zip(v, base)])))
    base_cam = statistics.median(ms[args.camera_sizes[0]])
    base_lidar = statistics.median(ms[args.lidar_rates[0]])
    cmd = command_line("sensor_resolution.py", argv)
    lines = [
        f"Command: {cmd} (town05, {args.rounds} rounds, one core, medians; machine load "
        f"average {os.getloadavg()[0]:.1f} on 2 cores during the run).",
        "",
        "| 3 RGB cameras | median ms | of the first | model input moves (8-bit levels) |",
        "|---|---:|---:|---:|",
        *[f"| {w} x {h} | {statistics.median(ms[(w, h)]):.1f} | "
          f"{statistics.median(ms[(w, h)]) / base_cam:.2f} | {statistics.mean(diff[(w, h)]):.2f} |"
          for w, h in args.camera_sizes],
        "",
        "| LiDAR points per second | median ms | of the first | returns on the cpu grid |",
        "|---|---:|---:|---:|",
        *[f"| {r:.0f} | {statistics.median(ms[r]):.1f} | "
          f"{statistics.median(ms[r]) / base_lidar:.2f} | {statistics.median(grid[r]):.0f} |"
          for r in args.lidar_rates],
    ]
    body = "\n".join(lines)
    publish(body, args.out, BEGIN, END, "Sensor resolution", not args.no_write)
    return 0


if __name__ == "__main__":
    sys.exit(main())
