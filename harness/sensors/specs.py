"""CARLA-style sensor declarations, parsed and validated into frozen records.

An agent's ``sensors()`` returns a list of dicts with CARLA's keys; the rig
builds exactly those. :func:`parse_sensor_specs` rejects a bad declaration
with a :class:`SensorSpecError` that names the sensor and the problem.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any

MAX_SENSOR_RADIUS_M = 3.0
"""Leaderboard ``MAX_ALLOWED_RADIUS_SENSOR`` (``autoagents/agent_wrapper.py``)."""
MAX_IMAGE_SIDE_PX = 4096
"""Largest camera width or height accepted."""


class SensorSpecError(ValueError):
    """An invalid sensor declaration (the message names the sensor id)."""


class SensorType(enum.Enum):
    """Declarable sensor types (CARLA blueprint ids)."""

    RGB = "sensor.camera.rgb"
    SEMANTIC = "sensor.camera.semantic_segmentation"
    DEPTH = "sensor.camera.depth"
    LIDAR = "sensor.lidar.ray_cast"
    GNSS = "sensor.other.gnss"
    IMU = "sensor.other.imu"
    SPEEDOMETER = "sensor.speedometer"

    @property
    def is_camera(self) -> bool:
        return self in (SensorType.RGB, SensorType.SEMANTIC, SensorType.DEPTH)


@dataclass(frozen=True)
class CameraParams:
    """Camera intrinsics: ``width``, ``height`` in px, horizontal ``fov`` in degrees."""

    width: int
    height: int
    fov: float


@dataclass(frozen=True)
class LidarParams:
    """LiDAR attributes (CARLA names; defaults are the leaderboard-1.0 values).

    Attributes:
        channels: number of lasers, spread evenly from ``upper_fov`` to ``lower_fov``.
        range: maximum 3-D range, m.
        upper_fov, lower_fov: elevation of the top and bottom laser, degrees.
        rotation_frequency: sweeps per second, Hz (one full 360 deg sweep per period).
        points_per_second: rays per second; a sweep has
            ``round(points_per_second / (rotation_frequency * channels))`` azimuth columns.
        atmosphere_attenuation_rate: intensity = reflectivity * exp(-rate * distance).
        dropoff_general_rate: fraction of points dropped at random (CARLA's
            attribute; leaderboard 1.0 forces 0.45, our default is 0).
        noise_stddev: range noise, m (before weather noise).
    """

    channels: int = 64
    range: float = 85.0
    upper_fov: float = 10.0
    lower_fov: float = -30.0
    rotation_frequency: float = 10.0
    points_per_second: float = 600000.0
    atmosphere_attenuation_rate: float = 0.004
    dropoff_general_rate: float = 0.0
    noise_stddev: float = 0.0

    @property
    def columns(self) -> int:
        """Azimuth columns of one sweep."""
        return int(round(self.points_per_second / (self.rotation_frequency * self.channels)))


@dataclass(frozen=True)
class GnssParams:
    """GNSS noise (CARLA attribute names): std and bias of lat/lon in degrees, alt in m."""

    noise_alt_stddev: float = 0.0
    noise_lat_stddev: float = 0.0
    noise_lon_stddev: float = 0.0
    noise_alt_bias: float = 0.0
    noise_lat_bias: float = 0.0
    noise_lon_bias: float = 0.0
    noise_seed: int = 0


@dataclass(frozen=True)
class ImuParams:
    """IMU noise (CARLA attribute names): accelerometer m/s^2, gyroscope rad/s."""

    noise_accel_stddev_x: float = 0.0
    noise_accel_stddev_y: float = 0.0
    noise_accel_stddev_z: float = 0.0
    noise_gyro_stddev_x: float = 0.0
    noise_gyro_stddev_y: float = 0.0
    noise_gyro_stddev_z: float = 0.0
    noise_gyro_bias_x: float = 0.0
    noise_gyro_bias_y: float = 0.0
    noise_gyro_bias_z: float = 0.0
    noise_seed: int = 0


@dataclass(frozen=True)
class SensorSpec:
    """One validated sensor declaration.

    Attributes:
        type: the sensor kind.
        id: unique id; the key of its entry in ``input_data``.
        x, y, z: mounting position in the ego frame (x forward, y right, z up), m.
        roll, pitch, yaw: mounting angles, degrees (CARLA: yaw > 0 turns right).
        period: seconds between renders (0 = every tick); in between, the last
            frame is repeated. Cameras: ``sensor_tick``; LiDAR: the larger of
            ``sensor_tick`` and ``1 / rotation_frequency``; speedometer:
            ``1 / reading_frequency``.
        camera, lidar, gnss, imu: the kind-specific parameters (None otherwise).
    """

    type: SensorType
    id: str
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0
    period: float = 0.0
    camera: CameraParams | None = None
    lidar: LidarParams | None = None
    gnss: GnssParams | None = None
    imu: ImuParams | None = None


_POSE = ("x", "y", "z", "roll", "pitch", "yaw")
_KIND_KEYS: dict[SensorType, tuple[str, ...]] = {
    SensorType.RGB: ("width", "height", "fov"),
    SensorType.SEMANTIC: ("width", "height", "fov"),
    SensorType.DEPTH: ("width", "height", "fov"),
    SensorType.LIDAR: tuple(f.name for f in fields(LidarParams)),
    SensorType.GNSS: tuple(f.name for f in fields(GnssParams)),
    SensorType.IMU: tuple(f.name for f in fields(ImuParams)),
    SensorType.SPEEDOMETER: ("reading_frequency",),
}


def _number(sid: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise SensorSpecError(f"sensor '{sid}': '{key}' must be a finite number, got {value!r}")
    return float(value)


def _int(sid: str, key: str, value: Any, lo: int, hi: int) -> int:
    v = _number(sid, key, value)
    if v != int(v) or not lo <= v <= hi:
        raise SensorSpecError(
            f"sensor '{sid}': '{key}' must be an integer in [{lo}, {hi}], got {value!r}")
    return int(v)


def _kind_params(kind: SensorType, sid: str, d: Mapping[str, Any]) -> dict[str, Any]:
    if kind.is_camera:
        for key in ("width", "height", "fov"):
            if key not in d:
                raise SensorSpecError(
                    f"sensor '{sid}': missing key '{key}' (cameras need width, height, fov)")
        w = _int(sid, "width", d["width"], 1, MAX_IMAGE_SIDE_PX)
        h = _int(sid, "height", d["height"], 1, MAX_IMAGE_SIDE_PX)
        fov = _number(sid, "fov", d["fov"])
        if not 0.0 < fov < 180.0:
            raise SensorSpecError(f"sensor '{sid}': fov must be in (0, 180) degrees, got {fov}")
        return {"camera": CameraParams(w, h, fov), "period": _tick(sid, d)}
    if kind is SensorType.LIDAR:
        return _lidar_params(sid, d)
    if kind in (SensorType.GNSS, SensorType.IMU):
        cls = GnssParams if kind is SensorType.GNSS else ImuParams
        vals = {}
        for f in fields(cls):
            if f.name in d:
                vals[f.name] = (_int(sid, f.name, d[f.name], 0, 2**31 - 1) if f.name == "noise_seed"
                                else _number(sid, f.name, d[f.name]))
                if "stddev" in f.name and vals[f.name] < 0:
                    raise SensorSpecError(f"sensor '{sid}': '{f.name}' must be >= 0")
        key = "gnss" if kind is SensorType.GNSS else "imu"
        return {key: cls(**vals), "period": _tick(sid, d)}
    freq = _number(sid, "reading_frequency", d.get("reading_frequency", 20.0))
    if freq <= 0:
        raise SensorSpecError(f"sensor '{sid}': reading_frequency must be > 0 Hz, got {freq}")
    return {"period": 1.0 / freq}


def _tick(sid: str, d: Mapping[str, Any]) -> float:
    tick = _number(sid, "sensor_tick", d.get("sensor_tick", 0.0))
    if tick < 0:
        raise SensorSpecError(f"sensor '{sid}': sensor_tick must be >= 0 s, got {tick}")
    return tick


def _lidar_params(sid: str, d: Mapping[str, Any]) -> dict[str, Any]:
    vals: dict[str, Any] = {}
    for f in fields(LidarParams):
        if f.name in d:
            vals[f.name] = (_int(sid, f.name, d[f.name], 1, 256) if f.name == "channels"
                            else _number(sid, f.name, d[f.name]))
    p = LidarParams(**vals)
    problems = []
    if p.range <= 0:
        problems.append(f"range must be > 0 m, got {p.range}")
    if not -90.0 <= p.lower_fov < p.upper_fov <= 90.0 and not (
        p.channels == 1 and p.lower_fov == p.upper_fov
    ):
        problems.append(
            f"need -90 <= lower_fov < upper_fov <= 90, got {p.lower_fov}, {p.upper_fov}")
    if p.rotation_frequency <= 0:
        problems.append(f"rotation_frequency must be > 0 Hz, got {p.rotation_frequency}")
    elif p.points_per_second <= 0 or p.columns < 1:
        problems.append(f"points_per_second {p.points_per_second} gives no azimuth column")
    if not 0.0 <= p.dropoff_general_rate < 1.0:
        problems.append(f"dropoff_general_rate must be in [0, 1), got {p.dropoff_general_rate}")
    if p.noise_stddev < 0 or p.atmosphere_attenuation_rate < 0:
        problems.append("noise_stddev and atmosphere_attenuation_rate must be >= 0")
    if problems:
        raise SensorSpecError(f"sensor '{sid}': " + "; ".join(problems))
    return {"lidar": p, "period": max(_tick(sid, d), 1.0 / p.rotation_frequency)}


def parse_sensor_spec(d: Mapping[str, Any]) -> SensorSpec:
    """Validate one CARLA-style sensor dict into a :class:`SensorSpec`."""
    if not isinstance(d, Mapping):
        raise SensorSpecError(f"a sensor declaration must be a dict, got {type(d).__name__}")
    sid = d.get("id")
    if not isinstance(sid, str) or not sid:
        raise SensorSpecError(f"sensor declaration {dict(d)!r}: missing or empty 'id'")
    if "type" not in d:
        raise SensorSpecError(f"sensor '{sid}': missing key 'type'")
    try:
        kind = SensorType(d["type"])
    except ValueError:
        known = ", ".join(t.value for t in SensorType)
        raise SensorSpecError(
            f"sensor '{sid}': unknown type {d['type']!r} (known: {known})") from None
    allowed = {"type", "id", "sensor_tick", *_POSE, *_KIND_KEYS[kind]}
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise SensorSpecError(
            f"sensor '{sid}': unknown key(s) {unknown} for {kind.value} "
            f"(allowed: {sorted(allowed)})"
        )
    pose = {}
    for key in _POSE:
        if key not in d:
            if kind is SensorType.SPEEDOMETER:
                continue
            raise SensorSpecError(f"sensor '{sid}': missing key '{key}'")
        pose[key] = _number(sid, key, d[key])
    radius = math.sqrt(sum(pose.get(k, 0.0) ** 2 for k in ("x", "y", "z")))
    if radius > MAX_SENSOR_RADIUS_M:
        raise SensorSpecError(
            f"sensor '{sid}': mounted {radius:.2f} m from the car, more than CARLA's "
            f"{MAX_SENSOR_RADIUS_M} m limit"
        )
    if kind is SensorType.LIDAR and (pose["roll"] != 0.0 or pose["pitch"] != 0.0):
        raise SensorSpecError(f"sensor '{sid}': a LiDAR must be level (roll = pitch = 0)")
    return SensorSpec(type=kind, id=sid, **pose, **_kind_params(kind, sid, d))


def parse_sensor_specs(decls: Sequence[Mapping[str, Any]]) -> tuple[SensorSpec, ...]:
    """Validate a whole declaration list (ids must be unique)."""
    if isinstance(decls, Mapping | str) or not isinstance(decls, Sequence):
        raise SensorSpecError("sensors() must return a list of sensor dicts")
    specs = tuple(parse_sensor_spec(d) for d in decls)
    seen: set[str] = set()
    for s in specs:
        if s.id in seen:
            raise SensorSpecError(f"sensor '{s.id}': duplicate id")
        seen.add(s.id)
    return specs


def default_interactionnet_sensors(width: int = 320, height: int = 160) -> list[dict[str, Any]]:
    """The InteractionNet rig: 3 RGB cameras (yaw -60/0/+60, FOV 120), a 64-channel
    LiDAR (+10..-30 deg, 85 m, 10 Hz) at z = 2.4 m, GNSS, IMU and speedometer."""
    cams = [
        {"type": SensorType.RGB.value, "id": f"rgb_{name}", "x": 1.3, "y": 0.0, "z": 2.3,
         "roll": 0.0, "pitch": 0.0, "yaw": yaw, "width": width, "height": height, "fov": 120.0}
        for name, yaw in (("left", -60.0), ("front", 0.0), ("right", 60.0))
    ]
    pose0 = {"x": 0.0, "y": 0.0, "z": 2.4, "roll": 0.0, "pitch": 0.0, "yaw": 0.0}
    return cams + [
        {"type": SensorType.LIDAR.value, "id": "lidar", **pose0, "channels": 64, "range": 85.0,
         "upper_fov": 10.0, "lower_fov": -30.0, "rotation_frequency": 10.0,
         "points_per_second": 600000},
        {"type": SensorType.GNSS.value, "id": "gps", **pose0},
        {"type": SensorType.IMU.value, "id": "imu", **pose0},
        {"type": SensorType.SPEEDOMETER.value, "id": "speed", "reading_frequency": 20},
    ]


TELEPHOTO_ID = "tel_rgb"
"""The telephoto camera's sensor id (LAV's ``TEL_RGB``)."""


def telephoto_camera(width: int = 480, height: int = 288, fov: float = 40.0) -> dict[str, Any]:
    """LAV's brake-classifier camera (agents spec A2.1: 480x288 px, FOV 40, looking ahead),
    on InteractionNet's camera mount (x 1.3, z 2.3 m). A lit lamp 30 m ahead is
    0.26 * 659 / 30 = 5.7 px wide in it, against 0.8 px in the 120-degree front camera."""
    return {"type": SensorType.RGB.value, "id": TELEPHOTO_ID, "x": 1.3, "y": 0.0, "z": 2.3,
            "roll": 0.0, "pitch": 0.0, "yaw": 0.0, "width": width, "height": height,
            "fov": fov}
