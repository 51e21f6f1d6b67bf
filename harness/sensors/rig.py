"""SensorRig: builds the declared sensors and renders ``input_data`` each tick.

``SensorRig(specs, town_map, weather, daytime, seed)`` validates the
declaration (:mod:`harness.sensors.specs`) and ``rig.render(state)`` returns
``{sensor_id: (frame, data)}`` like CARLA's ``input_data``:

* ``sensor.camera.rgb``: (H, W, 3) uint8 **BGR**;
* ``sensor.camera.semantic_segmentation``: (H, W) uint8 class ids
  (:mod:`harness.sensors.semantic`);
* ``sensor.camera.depth``: (H, W) float32 metres along the optical axis;
* ``sensor.lidar.ray_cast``: (N, 4) float32 x, y, z, intensity (sensor frame);
* ``sensor.other.gnss``: (3,) lat, lon, alt; ``sensor.other.imu``: (7,);
* ``sensor.speedometer``: ``{'speed': float}``.

Rates: a sensor renders when its period (``SensorSpec.period``) has elapsed
in simulation time (slot ``floor(t / period)`` changed); otherwise its last
``(frame, data)`` is repeated, like CARLA. ``frame`` is the WorldState frame of
the render. Cameras that share a pose and intrinsics share one render (an RGB,
a semantic and a depth camera declared together cost one rasterisation).
Arrays handed out are read-only. Noise and rain are seeded per
``(seed, frame, sensor)``, so a rerun gives identical data.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from harness.sensors.camera import CameraModel
from harness.sensors.gnss import read_gnss
from harness.sensors.imu import read_imu
from harness.sensors.lidar import LidarModel, LidarSweep
from harness.sensors.scene import Scene, build_scene, town_scene
from harness.sensors.shading import render_rgb
from harness.sensors.specs import (
    SensorSpec,
    SensorSpecError,
    SensorType,
    default_interactionnet_sensors,
    parse_sensor_specs,
)
from harness.sensors.speedometer import read_speed
from harness.sensors.weather import make_look
from harness.world.state import WorldState

__all__ = ["SensorRig", "SensorSpec", "SensorSpecError", "SensorType",
           "default_interactionnet_sensors", "parse_sensor_specs"]


def _readonly(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        x.setflags(write=False)
    return x


def _coerce(specs: Sequence[Mapping[str, Any] | SensorSpec]) -> tuple[SensorSpec, ...]:
    if isinstance(specs, Sequence) and specs and all(isinstance(s, SensorSpec) for s in specs):
        ids = [s.id for s in specs]  # type: ignore[union-attr]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise SensorSpecError(f"sensor '{dup[0]}': duplicate id")
        return tuple(specs)  # type: ignore[arg-type]
    return parse_sensor_specs(specs)  # type: ignore[arg-type]


class SensorRig:
    """The declared sensors of one agent on one route.

    Args:
        specs: CARLA-style sensor dicts (or already parsed :class:`SensorSpec`).
        town_map: the static map: anything with ``.layers`` (MapLayers),
            ``.traffic_lights`` and ``.stop_signs``.
        weather: one of ``routes.spec.ALL_WEATHERS``; daytime: one of ``DAYTIMES``.
        seed: seeds the look (sun azimuth), noise and rain.
    Raises:
        SensorSpecError: an invalid declaration; ValueError: unknown weather/daytime.
    """

    def __init__(self, specs: Sequence[Mapping[str, Any] | SensorSpec], town_map: Any,
                 weather: str = "Clear", daytime: str = "Noon", seed: int = 0) -> None:
        self.specs: tuple[SensorSpec, ...] = _coerce(specs)
        self.look = make_look(weather, daytime, seed)
        self.seed = int(seed)
        self.town = town_scene(town_map)
        self._index = {s.id: k for k, s in enumerate(self.specs)}
        self._cams: dict[tuple, CameraModel] = {}
        self._cam_of: dict[str, CameraModel] = {}
        for s in self.specs:
            if s.type.is_camera:
                assert s.camera is not None
                key = (s.x, s.y, s.z, s.roll, s.pitch, s.yaw, s.camera.width, s.camera.height,
                       s.camera.fov)
                self._cam_of[s.id] = self._cams.setdefault(key, CameraModel(s))
        self._rgb_cams = {id(self._cam_of[s.id]) for s in self.specs if s.type is SensorType.RGB}
        self._lidars = {s.id: LidarModel(s) for s in self.specs if s.type is SensorType.LIDAR}
        self._last: dict[str, tuple[int, Any]] = {}
        self._slot: dict[str, int] = {}
        self._sweeps: dict[str, LidarSweep] = {}
        self._last_frame = -1

    def reset(self) -> None:
        """Forget every last frame (the next render renders everything)."""
        self._last.clear()
        self._slot.clear()
        self._sweeps.clear()
        self._last_frame = -1

    def _rng(self, sid: str, frame: int) -> np.random.Generator:
        return np.random.default_rng([self.seed, frame, self._index[sid]])

    def _due(self, s: SensorSpec, t: float) -> bool:
        slot = int(math.floor(t / s.period + 1e-6)) if s.period > 0 else -1
        if s.id in self._last and s.period > 0 and self._slot.get(s.id) == slot:
            return False
        self._slot[s.id] = slot
        return True

    def render(self, state: WorldState) -> dict[str, tuple[int, Any]]:
        """``{sensor_id: (frame, data)}`` for every declared sensor."""
        if state.frame < self._last_frame:
            self.reset()
        self._last_frame = state.frame
        due = [s for s in self.specs if self._due(s, state.t)]
        scene: Scene | None = None
        if any(s.type.is_camera or s.type is SensorType.LIDAR for s in due):
            scene = build_scene(state, self.town)
        rasters: dict[int, Any] = {}
        for s in due:
            self._last[s.id] = (state.frame, _readonly(self._measure(s, state, scene, rasters)))
        return {s.id: self._last[s.id] for s in self.specs}

    def _measure(self, s: SensorSpec, state: WorldState, scene: Scene | None,
                 rasters: dict[int, Any]) -> Any:
        if s.type.is_camera:
            assert scene is not None
            cam = self._cam_of[s.id]
            r = rasters.get(id(cam))
            if r is None:
                r = rasters[id(cam)] = cam.rasterize(scene, want_cells=id(cam) in self._rgb_cams)
            if s.type is SensorType.RGB:
                return render_rgb(cam, r, self.look, state.ego, self._rng(s.id, state.frame))
            if s.type is SensorType.SEMANTIC:
                return cam.semantic(r)
            return cam.depth(r)
        if s.type is SensorType.LIDAR:
            assert scene is not None
            sweep = self._lidars[s.id].sweep(scene, self.look, self._rng(s.id, state.frame))
            self._sweeps[s.id] = sweep
            return sweep.points
        if s.type is SensorType.GNSS:
            return read_gnss(s, state.ego, self._rng(s.id, state.frame))
        if s.type is SensorType.IMU:
            return read_imu(s, state.ego, self._rng(s.id, state.frame))
        return read_speed(state.ego)

    def lidar_sweep(self, sensor_id: str) -> LidarSweep:
        """The last sweep of a LiDAR with its per-point semantic labels (for data collection)."""
        return self._sweeps[sensor_id]
