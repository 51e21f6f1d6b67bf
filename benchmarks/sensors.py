"""Cost of the full sensor set in a dense scene, against highway-env's bare step.

Scene: the real :class:`~harness.world.world.World` in ``--town`` (town05), the ego at the
spawn point with the most spawn points within 100 m, traffic density 1 capped at
``--vehicles`` (100) background vehicles, pedestrians at density 0.5.
Sensor set: the InteractionNet rig (3 RGB cameras 320x160 FOV 120, 64-channel LiDAR, GNSS,
IMU, speedometer) plus 3 semantic cameras at the same poses; every round renders all of
them (``rig.reset()`` first, so the 10 Hz LiDAR is included every time).
Baseline: ``highway-v0`` with the same number of vehicles, one bare
``road.act(); road.step(dt)`` (no observation, no rendering).

Each round times, back to back (so machine load hits all of them alike): the world step,
the full sensor set, the cameras alone, the LiDAR alone and the highway-env step. One core:
OMP/MKL/OpenBLAS threads 1 and ``cv2.setNumThreads(1)``. Prints medians and writes them to
docs/performance.md between the sensors markers (``--no-write`` to skip).

    .venv/bin/python benchmarks/sensors.py
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import re  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import gymnasium as gym  # noqa: E402
import highway_env  # noqa: E402, F401  (registers highway-v0)
import numpy as np  # noqa: E402

from harness.sensors import SensorRig, default_interactionnet_sensors  # noqa: E402
from harness.world.config import WorldConfig  # noqa: E402
from harness.world.control import VehicleControl  # noqa: E402
from harness.world.state import ActorClass  # noqa: E402
from harness.world.towns import get_town  # noqa: E402
from harness.world.world import World  # noqa: E402
from routes.spec import RouteSpec  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- sensors:begin -->", "<!-- sensors:end -->"


def dense_world(town: str, vehicles: int, seed: int) -> tuple[World, object]:
    """The World at the densest spawn point of ``town``, a few ticks after reset."""
    m = get_town(town)
    sp = np.asarray(m.spawn_points)
    d = np.hypot(sp[:, None, 0] - sp[None, :, 0], sp[:, None, 1] - sp[None, :, 1])
    k = int(np.argmax((d < 100).sum(1)))
    far = int(np.flatnonzero(d[k] > 300)[0])
    route = RouteSpec("bench", town, ((float(sp[k, 0]), float(sp[k, 1])),
                                      (float(sp[far, 0]), float(sp[far, 1]))),
                      traffic_density=1.0, pedestrian_density=0.5, seed=seed)
    world = World(WorldConfig(max_vehicles=vehicles, ego_clearance=8.0))
    state = world.reset(route, seed)
    for _ in range(10):
        state = world.step(VehicleControl(throttle=0.3))
    return world, state


def highway(vehicles: int, seed: int):
    """highway-v0 with ``vehicles`` vehicles in total (ego included), reset."""
    env = gym.make("highway-v0", config={"vehicles_count": vehicles - 1, "duration": 10_000,
                                         "lanes_count": 4})
    env.reset(seed=seed)
    road = env.unwrapped.road
    dt = 1.0 / env.unwrapped.config["simulation_frequency"]
    return env, road, dt


def rigs(world: World) -> dict[str, SensorRig]:
    decls = default_interactionnet_sensors()
    sems = [dict(d, type="sensor.camera.semantic_segmentation", id=d["id"].replace("rgb", "sem"))
            for d in decls[:3]]
    args = (world.map, "Clear", "Noon", 0)
    return {"full": SensorRig(decls + sems, *args), "cameras": SensorRig(decls[:3] + sems, *args),
            "lidar": SensorRig([decls[3]], *args)}


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--town", default="town05")
    parser.add_argument("--vehicles", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-write", action="store_true")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    world, state = dense_world(args.town, args.vehicles, args.seed)
    env, road, dt = highway(args.vehicles, args.seed)
    rig = rigs(world)
    for r in rig.values():  # warm-up: per-town caches, ground raster window
        r.render(state)
    times: dict[str, list[float]] = {k: [] for k in ("world", "full", "cameras", "lidar", "hw")}
    holder = {"state": state}
    control = VehicleControl(throttle=0.3)
    n_seen = []
    for _ in range(args.rounds):
        times["world"].append(timed(lambda: holder.__setitem__("state", world.step(control))))
        st = holder["state"]
        for name, r in rig.items():
            r.reset()
            times[name].append(timed(lambda r=r, st=st: r.render(st)))
        times["hw"].append(timed(lambda: (road.act(), road.step(dt))))
        a = st.actors
        near = np.hypot(a.x - st.ego.x, a.y - st.ego.y) < 130.0
        n_seen.append(int((near & (a.cls == ActorClass.VEHICLE)).sum()))
    med = {k: statistics.median(v) for k, v in times.items()}
    n_veh = int((st.actors.cls == ActorClass.VEHICLE).sum())
    rows = [
        ("full sensor set: 3 RGB + 3 semantic 320x160, LiDAR 64 ch, GNSS, IMU, speed",
         med["full"]),
        ("  of which the 6 cameras alone (3 renders)", med["cameras"]),
        ("  of which the LiDAR alone (one 360 deg sweep)", med["lidar"]),
        (f"world step ({n_veh} vehicles, {len(st.actors)} actors)", med["world"]),
        ("world step + full sensor set", med["world"] + med["full"]),
        (f"highway-env highway-v0 bare step ({len(road.vehicles)} vehicles)", med["hw"]),
    ]
    load = os.getloadavg()[0]
    lines = [
        f"Command: `.venv/bin/python benchmarks/sensors.py` ({args.town}, {args.rounds} rounds, "
        f"one core, medians; vehicles within 130 m of the ego: median {int(np.median(n_seen))}; "
        f"machine load average {load:.1f} on 2 cores during the run).",
        "",
        "| what | median ms |",
        "|---|---|",
        *[f"| {name} | {ms:.1f} |" for name, ms in rows],
        "",
        f"Ratio full sensor set / highway-env bare step: **{med['full'] / med['hw']:.2f}**; "
        f"(world step + sensors) / highway-env bare step: "
        f"**{(med['world'] + med['full']) / med['hw']:.2f}**.",
    ]
    print("\n".join(lines))
    env.close()
    if not args.no_write:
        text = DOC.read_text()
        block = BEGIN + "\n" + "\n".join(lines) + "\n" + END
        new = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: block, text, flags=re.S)
        DOC.write_text(new)


if __name__ == "__main__":
    main()
