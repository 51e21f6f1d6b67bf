"""InteractionNetAgent: the SENSORS-track driving agent (registered as ``interactionnet``).

Inputs: the three RGB cameras, the LiDAR, GNSS, IMU and speedometer of
``harness.sensors.specs.default_interactionnet_sensors`` (the rig ``ib-collect`` records
with), nothing privileged. Each tick:

1. pose from GNSS (lat/lon -> world x, y with the sensor's geo-reference) and the IMU
   compass; the route planner (:mod:`.navigation`) turns the downsampled GNSS route of
   ``set_global_plan`` into the ego-frame target point and the behaviour command;
2. on each new camera frame (the cameras declare ``sensor_tick = model_every / 20 Hz``,
   default 2: 10 Hz, the LiDAR's rate, so the cameras render only when the model reads
   them, and so does the LiDAR when the model reads one sweep; the first tick always), the
   model runs on the images (resized to ``image_hw``), the LiDAR in the ego frame, the
   camera projections, command, target and speed (without the BEV map head, which only
   trains); its plan and predictions are kept in the world frame;
3. every tick, the kept plan and predictions are moved into the current ego frame and the
   collision-aware controller (:mod:`.controller`) gives the control.

The plan is published every tick in ``self.plan`` (world frame, for ``--record``).
Predictions of other vehicles are published in ``self.predictions`` on model ticks, in
the world frame with absolute times. A sensor agent does not know the simulator's actor
ids, so each predicted vehicle gets a negative key ``-(k + 1)`` (k: its rank among this
tick's predictions); negative keys never name a real actor (ids start at 1). The
runner's metric must associate them with actors (see the module's note in the report).

Configuration (``--agent-config``): a ``.pt`` checkpoint, or a JSON file
``{"checkpoint": path, "model_every": 2, "det_min_score": [0.4, 0.3], "threads": 1}`` (see
:class:`~.settings.AgentSettings`); default ``checkpoints/cpu.pt`` next to this file. With
``"light_checkpoint"`` the agent also declares LAV's telephoto camera, and on each model tick
the traffic-light classifier (:mod:`.light`) reads it: its probability replaces the stop
head's in the controller's forced stop.
A missing or corrupt checkpoint raises :class:`~.checkpoint.CheckpointError` from
:meth:`InteractionNetAgent.setup` and from :meth:`InteractionNetAgent.validate_setup`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import torch

from agents.api import AutonomousAgent, Track, VehicleControl
from harness.sensors.specs import TELEPHOTO_ID

from . import checkpoint as ckpt
from .controller import CollisionAwareController, ControllerDebug, PlanForControl
from .dataset import camera_projections, rig_cameras
from .light import light_input, load_light
from .navigation import RouteNavigator, behavior, compass_to_yaw, to_ego
from .records import InteractionNetInput
from .settings import (  # noqa: F401 - re-exported: the agent's settings live there
    DEFAULT_CHECKPOINT,
    DEFAULT_DET_MIN_SCORE,
    AgentSettings,
    _resolve_config,
    navigator_config,
)
from .sweeps import SweepBuffer, stack_sweeps

SIM_HZ = 20.0
"""The simulation rate the agent assumes (CARLA leaderboard: 20 Hz)."""
SWEEP_MARGIN_M = 10.0
"""A kept sweep holds the points up to this far off the BEV grid: the ego's motion over the
stacked slices (0.5 s) can bring them onto it."""


def _to_world(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """(..., 2) ego-frame points (x forward, y right) -> world, for ``pose`` (x, y, yaw)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    f, left = xy[..., 0], -xy[..., 1]
    return np.stack([pose[0] + c * f - s * left, pose[1] + s * f + c * left], axis=-1)


def _to_ego(xy: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_to_world`."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    d = xy - pose[:2]
    return np.stack([c * d[..., 0] + s * d[..., 1], s * d[..., 0] - c * d[..., 1]], axis=-1)


class InteractionNetAgent(AutonomousAgent):
    """InteractionNet on the SENSORS track (see the module docstring).

    Attributes:
        model: the network (eval mode). config: its config.
        last_debug: the controller's last :class:`ControllerDebug`.
        command: the behaviour index (:class:`~.config.Behavior`) of the last tick, or -1.
        target: the navigator's GNSS target of the last tick, world (2,) m, or None.
        model_ms: wall time of each model run, ms (for the inference benchmark).
        default_checkpoint: used when ``--agent-config`` names none (class attribute).
    """

    default_checkpoint: Path = DEFAULT_CHECKPOINT

    @classmethod
    def validate_setup(cls, path_to_conf_file: str | None) -> None:
        """Check the checkpoint loads (for a command line's up-front check).

        Raises:
            CheckpointError: missing, corrupt or incompatible checkpoint / config.
        """
        # No torch compute here: the caller forks workers next.
        settings = _resolve_config(path_to_conf_file, cls.default_checkpoint)
        ckpt.check_model(settings.checkpoint)
        if settings.light_checkpoint is not None:
            load_light(settings.light_checkpoint)

    def setup(self, path_to_conf_file: str | None) -> None:
        """Load the checkpoint; the agent stays on the SENSORS track."""
        self.track = Track.SENSORS
        self.settings = _resolve_config(path_to_conf_file, self.default_checkpoint)
        torch.set_num_threads(self.settings.threads)
        self.model, self.checkpoint = ckpt.load_model(self.settings.checkpoint)
        self.model.config = dataclasses.replace(self.model.config,
                                                det_min_score=self.settings.det_min_score)
        self.config = self.model.config
        self.controller = CollisionAwareController(self.settings.controller)
        self.light = (None if self.settings.light_checkpoint is None
                      else load_light(self.settings.light_checkpoint)[0])
        self.light_p: float | None = None  # the light classifier's last probability
        self.navigator_config = dataclasses.replace(navigator_config(self.checkpoint),
                                                    **dict(self.settings.navigator))
        self._specs = self.sensors()
        self.projections = camera_projections(self._specs, self.config.image_hw)
        self._rgb_ids = [s["id"] for s in rig_cameras(self._specs)]
        self._lidar = next(s for s in self._specs if s["type"] == "sensor.lidar.ray_cast")
        self.navigator: RouteNavigator | None = None
        self.ticks = 0
        self.model_ms: list[float] = []
        self.last_debug: ControllerDebug | None = None
        self.command = -1
        self.target: np.ndarray | None = None
        self._kept: dict[str, Any] | None = None
        self._image_frame = -1
        self.sweeps = SweepBuffer(self.config.lidar_sweeps, self.config.sweep_gap_s)

    def sensors(self) -> list[dict]:
        """The InteractionNet rig (3 RGB cameras, LiDAR, GNSS, IMU, speedometer), and the
        telephoto camera when a light classifier is set."""
        from harness.sensors.specs import default_interactionnet_sensors, telephoto_camera

        settings = getattr(self, "settings", AgentSettings())  # before setup: the default
        every = settings.model_every
        specs = default_interactionnet_sensors()
        if settings.light_checkpoint is not None:
            specs.append(telephoto_camera())
        # Sensors render only as often as the model reads them: the cameras always, the
        # LiDAR when the model reads only the current sweep (the rig keeps its 10 Hz floor,
        # so at the default 10 Hz model this changes nothing).
        single_sweep = getattr(getattr(self, "config", None), "lidar_sweeps", 0) == 1
        for s in specs:
            if s["type"] == "sensor.camera.rgb" or (
                    single_sweep and s["type"] == "sensor.lidar.ray_cast"):
                s["sensor_tick"] = every / SIM_HZ
            if s["type"] == "sensor.camera.rgb" and s["id"] != TELEPHOTO_ID and (
                    settings.camera_size is not None):
                s["width"], s["height"] = settings.camera_size
            if s["type"] == "sensor.lidar.ray_cast" and (
                    settings.lidar_points_per_second is not None):
                s["points_per_second"] = settings.lidar_points_per_second
        return specs

    def set_global_plan(self, global_plan_gps, global_plan_world_coord) -> None:
        """Keep the downsampled plan and build the route planner on its GNSS points."""
        from harness.sensors.gnss import gnss_to_world

        super().set_global_plan(global_plan_gps, global_plan_world_coord)
        pts = np.array([gnss_to_world(g["lat"], g["lon"], g.get("z", 0.0))[:2]
                        for g, _ in self._global_plan])
        cmds = np.array([int(c) for _, c in self._global_plan])
        self.navigator = RouteNavigator(pts, cmds, self.navigator_config)

    # ------------------------------------------------------------------ inputs
    def _pose(self, input_data) -> tuple[np.ndarray, float]:
        from harness.sensors.gnss import gnss_to_world

        lat, lon, alt = (float(v) for v in input_data["gps"][1][:3])
        x, y, _ = gnss_to_world(lat, lon, alt)
        yaw = compass_to_yaw(float(input_data["imu"][1][6]))
        return np.array([x, y, yaw]), float(input_data["speed"][1]["speed"])

    def _lidar_ego(self, input_data, margin_m: float) -> np.ndarray:
        """(P, 4) float32 x, y, z, intensity of the current sweep in the ego frame, only the
        points on the BEV grid grown by ``margin_m`` on every side."""
        from harness.sensors.projection import sensor_to_ego

        cfg = self.config
        raw = np.asarray(input_data[self._lidar["id"]][1])  # (P, 4) x, y, z, intensity
        m = sensor_to_ego(_Mount(self._lidar))
        xyz = raw[:, :3].astype(np.float64) @ m[:3, :3].T + m[:3, 3]  # (P, 3) ego frame, m
        (x0, x1), (y0, y1) = cfg.x_range, cfg.y_range
        x, y = xyz[:, 0], xyz[:, 1]
        keep = np.flatnonzero((x >= x0 - margin_m) & (x < x1 + margin_m)
                              & (y >= y0 - margin_m) & (y < y1 + margin_m))
        # Only the kept points are cast and copied: most of a sweep's cost was copying all of it.
        pts = np.empty((keep.size, 4), np.float32)  # (P_kept, 4)
        pts[:, :3] = xyz[keep]
        pts[:, 3] = raw[keep, 3]
        return pts

    def _model_input(self, input_data, command: int, target: np.ndarray,
                     speed: float, pose: np.ndarray) -> InteractionNetInput:
        cfg = self.config
        h, w = cfg.image_hw
        imgs = [cv2.resize(np.asarray(input_data[i][1]), (w, h),
                           interpolation=cv2.INTER_AREA)[..., ::-1] for i in self._rgb_ids]
        images = torch.from_numpy(np.stack(imgs).transpose(0, 3, 1, 2).copy()).float() / 255.0
        if cfg.lidar_sweeps == 1:
            pts = self._lidar_ego(input_data, 0.0)  # (P_kept, 4)
        else:
            pts = stack_sweeps(self.sweeps.select(pose), cfg.lidar_raw_dim)  # (P, 4 + S)
            (x0, x1), (y0, y1) = cfg.x_range, cfg.y_range
            x, y = pts[:, 0], pts[:, 1]
            pts = pts[(x >= x0) & (x < x1) & (y >= y0) & (y < y1)]
        return InteractionNetInput(
            images=images[None], points=torch.from_numpy(pts),
            point_batch=torch.zeros(pts.shape[0], dtype=torch.long),
            projections=self.projections[None], command=torch.tensor([command]),
            target_point=torch.from_numpy(target.astype(np.float32))[None],
            speed=torch.tensor([speed], dtype=torch.float32))

    # ------------------------------------------------------------------ step
    def _run_model(self, input_data, pose, command, target, speed, timestamp) -> None:
        t0 = time.perf_counter()
        with torch.no_grad():
            out, _ = self.model(self._model_input(input_data, command, target, speed, pose),
                                run_bev_seg=False)  # the BEV map trains; it does not drive
        self.model_ms.append((time.perf_counter() - t0) * 1000.0)
        p = PlanForControl.from_output(out)
        if self.light is not None:  # the telephoto classifier replaces the stop head
            image = light_input(np.asarray(input_data[TELEPHOTO_ID][1]), self.light.config)
            with torch.no_grad():
                self.light_p = float(torch.sigmoid(self.light(image[None]))[0])
            p = dataclasses.replace(p, stop_probability=self.light_p)
        self._kept = {"pose": pose, "plan": p}
        times = timestamp + np.arange(1, p.plan.shape[0] + 1) / self.config.waypoint_hz
        others = _to_world(p.others_future, pose)  # (N, T, 2)
        self.predictions = {-(k + 1): (times, others[k]) for k in range(others.shape[0])}

    def _plan_now(self, pose: np.ndarray) -> PlanForControl:
        """The kept plan, predictions and pedestrians moved into the ego frame of ``pose``."""
        then, p = self._kept["pose"], self._kept["plan"]
        dyaw = pose[2] - then[2]  # ego-frame yaws (clockwise) grow as the ego turns left

        def move(xy: np.ndarray) -> np.ndarray:
            return _to_ego(_to_world(xy, then), pose)

        def move_pose(boxes: np.ndarray) -> np.ndarray:
            out = np.array(boxes, dtype=np.float64)
            if out.shape[0]:
                out[:, :2] = move(out[:, :2])
                out[:, 2] = out[:, 2] + dyaw
            return out

        return dataclasses.replace(p, plan=move(p.plan), others_future=move(p.others_future),
                                   others_pose=move_pose(p.others_pose),
                                   pedestrians=move_pose(p.pedestrians))

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float
                 ) -> VehicleControl:
        """Sense, (re)plan on each new camera frame, control every tick."""
        pose, speed = self._pose(input_data)
        if self.navigator is None:
            raise RuntimeError("set_global_plan was not called before run_step")
        target_w, road_option = self.navigator.step(pose[:2])
        self.target = target_w
        command = self.command = int(behavior(road_option))
        if self.config.lidar_sweeps > 1:  # keep each new sweep for the later time slices
            lidar_frame = int(input_data[self._lidar["id"]][0])
            if self.sweeps.is_new(lidar_frame):  # the rig repeats a sweep between rotations
                self.sweeps.add(lidar_frame, timestamp, pose,
                                self._lidar_ego(input_data, SWEEP_MARGIN_M))
        frame = int(input_data[self._rgb_ids[0]][0])
        if self._kept is None or frame != self._image_frame:  # a new camera frame
            self._image_frame = frame
            self._run_model(input_data, pose, command, to_ego(target_w, pose[:2], pose[2]),
                            speed, timestamp)
        self.ticks += 1
        self.plan = _to_world(self._kept["plan"].plan, self._kept["pose"])  # for --record
        control, self.last_debug = self.controller.step(self._plan_now(pose), speed, command)
        return control


class _Mount:
    """A CARLA mounting pose read from a sensor declaration dict."""

    def __init__(self, spec: dict[str, Any]) -> None:
        for key in ("x", "y", "z", "roll", "pitch", "yaw"):
            setattr(self, key, float(spec.get(key, 0.0)))


class InteractionNetIAgent(InteractionNetAgent):
    """InteractionNet-I (no local transformer), shipped as ``checkpoints/cpu-I.pt``."""

    default_checkpoint = DEFAULT_CHECKPOINT.with_name("cpu-I.pt")


class InteractionNetIIAgent(InteractionNetAgent):
    """InteractionNet-II (no global transformer), shipped as ``checkpoints/cpu-II.pt``."""

    default_checkpoint = DEFAULT_CHECKPOINT.with_name("cpu-II.pt")


class InteractionNetIIIAgent(InteractionNetAgent):
    """InteractionNet-III (neither transformer), shipped as ``checkpoints/cpu-III.pt``."""

    default_checkpoint = DEFAULT_CHECKPOINT.with_name("cpu-III.pt")
