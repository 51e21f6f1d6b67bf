"""Write the sample sensor images of docs/sensors.md into docs/img/sensors/.

One scene: town03 with traffic and pedestrians, the ego 25 m before the stop line of a
signalised junction, rendered by the InteractionNet rig (plus semantic cameras) under
several (weather, daytime) pairs. Files:

* ``rgb_<weather>_<daytime>.png``: the left, front and right RGB cameras side by side;
* ``semantic.png``: the three semantic cameras (CARLA palette);
* ``bev.png``: LiDAR point cloud from above coloured by the class of the surface hit
  (Clear / HardRain, dropout visible), and the BEV ground truth (road, lane line,
  unavailable) on the PointPillars grid x in [-10, 70] m (up), y in [-40, 40] m (right).

    .venv/bin/python scripts/sensor_samples.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from harness.sensors import SensorRig, default_interactionnet_sensors
from harness.sensors.privileged import POINTPILLARS_BEV, bev_semantic
from harness.sensors.semantic import PALETTE_RGB, colorize
from harness.world.config import WorldConfig
from harness.world.control import VehicleControl
from harness.world.towns import get_town
from harness.world.world import World
from routes.spec import RouteSpec

CONDITIONS = (("Clear", "Noon"), ("WetCloudy", "Sunset"), ("HardRain", "Night"),
              ("MidRain", "Dawn"))
OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "sensors"


def scene(town: str = "town03", light: int = 2, seed: int = 3):
    """World and state: the ego 25 m before the stop line of light ``light``."""
    m = get_town(town)
    sl = m.traffic_lights[light].stop_lines[0]
    lane = m.lane(sl.lane_index)
    start = lane.position(sl.s - 25.0, 0.0)
    nxt = m.lane(m.successors(sl.lane_index)[0])
    end = nxt.position(nxt.length, 0.0)
    route = RouteSpec("samples", town, ((float(start[0]), float(start[1])),
                                        (float(end[0]), float(end[1]))),
                      traffic_density=0.8, pedestrian_density=1.0, seed=seed)
    world = World(WorldConfig(ego_clearance=8.0))
    state = world.reset(route, seed)
    for _ in range(30):
        state = world.step(VehicleControl(brake=1.0))
    return world, state


def lidar_image(points: np.ndarray, labels: np.ndarray, grid=POINTPILLARS_BEV) -> np.ndarray:
    """(H, W, 3) BGR top view of a point cloud on the BEV grid (points dilated to 2 px)."""
    h, w = grid.shape
    img = np.zeros((h, w, 3), np.uint8)
    i = ((grid.x_max - points[:, 0]) / grid.resolution).astype(int)
    j = ((points[:, 1] - grid.y_min) / grid.resolution).astype(int)
    ok = (i >= 0) & (i < h) & (j >= 0) & (j < w)
    img[i[ok], j[ok]] = PALETTE_RGB[labels[ok]][:, ::-1]
    return cv2.dilate(img, np.ones((2, 2), np.uint8))


def bev_image(bev: np.ndarray) -> np.ndarray:
    """BEV ground truth in the paper's colours: road, lane line, unavailable area."""
    img = np.zeros(bev.shape[1:] + (3,), np.uint8)
    img[bev[2]] = (226, 217, 226)
    img[bev[0]] = (167, 70, 94)
    img[bev[1]] = (80, 30, 128)
    return img


def label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.putText(out, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1,
                cv2.LINE_AA)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    world, state = scene()
    decls = default_interactionnet_sensors()
    sems = [dict(d, type="sensor.camera.semantic_segmentation", id=d["id"].replace("rgb", "sem"))
            for d in decls[:3]]
    png = [cv2.IMWRITE_PNG_COMPRESSION, 9]
    clouds = {}
    for weather, daytime in CONDITIONS:
        rig = SensorRig(decls + sems, world.map, weather, daytime, seed=3)
        out = rig.render(state)
        strip = np.hstack([out[k][1] for k in ("rgb_left", "rgb_front", "rgb_right")])
        name = f"rgb_{weather.lower()}_{daytime.lower()}.png"
        cv2.imwrite(str(args.out / name), label(strip, f"{weather} {daytime}"), png)
        if (weather, daytime) == CONDITIONS[0]:
            sem = np.hstack([colorize(out[k][1]) for k in ("sem_left", "sem_front", "sem_right")])
            cv2.imwrite(str(args.out / "semantic.png"), sem, png)
        sweep = rig.lidar_sweep("lidar")
        clouds[weather] = label(lidar_image(sweep.points, sweep.labels),
                                f"LiDAR {weather} ({len(sweep.points)} pts)")
    gt = label(bev_image(bev_semantic(state.ego, world.map)), "BEV ground truth")
    cv2.imwrite(str(args.out / "bev.png"), np.hstack([clouds["Clear"], clouds["HardRain"], gt]),
                png)
    for p in sorted(args.out.glob("*.png")):
        print(f"{p.relative_to(args.out.parents[2])}: {p.stat().st_size // 1024} KB")


if __name__ == "__main__":
    main()
