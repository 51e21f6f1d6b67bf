"""Weather and daylight: the Longest6 table, and the look they give the sensors.

The 6 weathers and 6 daylights are metrics spec section 4.1 (transfuser@2022
``longest6_split/longest_weathers_*.xml``); ``Clear`` is the suites' default
(CARLA's ``WeatherParameters(sun_altitude_angle=70, cloudiness=30)`` of the
Town05 benchmarks; we use clouds 10 so that it is visibly clearer than Cloudy).

:func:`make_look` turns a (weather, daytime, seed) triple into a
:class:`Look`: the numbers the camera's colour pipeline and the LiDAR's noise
use. Everything is a pure function of its arguments (seeded, deterministic).
The look model itself (brightness curve, haze distances, LiDAR noise rates) is
our own design, not CARLA's: CARLA 0.9.10's LiDAR ignores the weather.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from routes.spec import ALL_WEATHERS, DAYTIMES


@dataclass(frozen=True)
class WeatherParams:
    """CARLA weather parameters (0-100 scales, wind as in the route XMLs)."""

    name: str
    cloudiness: float
    precipitation: float
    deposits: float
    wind: float


WEATHER_TABLE: dict[str, WeatherParams] = {
    w.name: w
    for w in (
        WeatherParams("Clear", 10.0, 0.0, 0.0, 0.35),
        WeatherParams("Cloudy", 80.0, 0.0, 0.0, 0.35),
        WeatherParams("Wet", 20.0, 0.0, 50.0, 0.35),
        WeatherParams("WetCloudy", 90.0, 0.0, 50.0, 0.35),
        WeatherParams("MidRain", 80.0, 30.0, 50.0, 0.40),
        WeatherParams("SoftRain", 90.0, 15.0, 50.0, 0.35),
        WeatherParams("HardRain", 90.0, 60.0, 100.0, 1.0),
    )
}
"""Weather name -> parameters (metrics spec 4.1; fog 0 and wetness 0 in all)."""

SUN_ALTITUDE_DEG: dict[str, float] = {
    "Night": -80.0, "Twilight": 0.0, "Dawn": 5.0, "Sunset": 15.0, "Morning": 35.0, "Noon": 75.0,
}
"""Daylight name -> sun altitude, degrees (metrics spec 4.1)."""

LIDAR_DROPOUT_PER_PRECIP = 0.004
"""Extra LiDAR dropout fraction per unit of precipitation (HardRain 60 -> 24 %)."""
LIDAR_NOISE_PER_PRECIP_M = 0.0015
"""Extra LiDAR range noise std per unit of precipitation, m (HardRain -> 9 cm)."""
LIDAR_BASE_NOISE_M = 0.0
"""LiDAR range noise std in dry weather, m (CARLA's default ``noise_stddev`` is 0)."""


@dataclass(frozen=True)
class Look:
    """What a (weather, daytime, seed) does to the sensors.

    Colours are BGR floats in [0, 1]. Attributes:
        weather, daytime: the names.
        sun_altitude: degrees; sun_dir: (3,) world unit vector towards the sun.
        light: (3,) BGR multiplier of lit surfaces (brightness times tint).
        direct: 0..1 strength of directional sun light (shading of box faces).
        contrast: 1 = unchanged; saturation: 1 = unchanged.
        visibility_m: distance at which haze leaves 5 % contrast (Koschmieder).
        haze: (3,) colour far surfaces fade to.
        sky_top, sky_horizon: (3,) sky colours at the zenith and the horizon.
        wet: 0..1 road wetness (darkening, sky reflection); rain: 0..1 streak density.
        wind: slant of the rain streaks.
        night: ego headlights on, vehicle lights and lamp glow drawn.
        lidar_dropout: fraction of LiDAR points dropped by the weather.
        lidar_noise_m: LiDAR range noise std from the weather, m.
    """

    weather: str
    daytime: str
    sun_altitude: float
    sun_dir: tuple[float, float, float]
    light: tuple[float, float, float]
    direct: float
    contrast: float
    saturation: float
    visibility_m: float
    haze: tuple[float, float, float]
    sky_top: tuple[float, float, float]
    sky_horizon: tuple[float, float, float]
    wet: float
    rain: float
    wind: float
    night: bool
    lidar_dropout: float
    lidar_noise_m: float


def _mix(a: tuple[float, ...], b: tuple[float, ...], t: float) -> tuple[float, float, float]:
    t = min(max(t, 0.0), 1.0)
    return tuple(float(x + (y - x) * t) for x, y in zip(a, b))  # type: ignore[return-value]


def check_weather(weather: str, daytime: str) -> None:
    """Raise ValueError naming the bad value and the allowed ones."""
    if weather not in WEATHER_TABLE:
        raise ValueError(f"unknown weather {weather!r}; use one of {list(ALL_WEATHERS)}")
    if daytime not in SUN_ALTITUDE_DEG:
        raise ValueError(f"unknown daytime {daytime!r}; use one of {list(DAYTIMES)}")


def sun_brightness(altitude_deg: float) -> float:
    """Ambient brightness 0.12 (night) .. 1 (high sun) from the sun altitude."""
    s = math.sin(math.radians(altitude_deg + 8.0)) / math.sin(math.radians(50.0))
    return 0.12 + 0.88 * min(max(s, 0.0), 1.0)


def make_look(weather: str, daytime: str, seed: int = 0) -> Look:
    """The sensor look of a weather and a daytime; ``seed`` fixes the sun azimuth."""
    check_weather(weather, daytime)
    w = WEATHER_TABLE[weather]
    alt = SUN_ALTITUDE_DEG[daytime]
    clouds, precip, wet = w.cloudiness / 100.0, w.precipitation / 100.0, w.deposits / 100.0
    azimuth = math.radians((137.508 * (seed % 1000) + 40.0) % 360.0)
    ca = math.cos(math.radians(alt))
    sun_dir = (ca * math.cos(azimuth), ca * math.sin(azimuth), math.sin(math.radians(alt)))

    bright = sun_brightness(alt) * (1.0 - 0.30 * clouds) * (1.0 - 0.25 * precip)
    warm = math.exp(-(((alt - 8.0) / 9.0) ** 2)) if alt > -2.0 else 0.0  # dawn / sunset glow
    night = alt < 0.0  # the LB1 evaluator switches the ego's lights on below 0 deg
    tint = _mix((1.0, 1.0, 1.0), (0.72, 0.88, 1.12), warm * (1.0 - 0.6 * clouds))
    if alt < -5.0:
        tint = (1.15, 0.95, 0.80)  # moonlit blue
    elif alt <= 0.5:
        tint = _mix(tint, (1.10, 0.90, 0.95), 0.6)  # twilight violet
    light = tuple(bright * t for t in tint)

    day_top, day_hor = (0.80, 0.55, 0.30), (0.92, 0.82, 0.72)
    dusk_top, dusk_hor = (0.62, 0.42, 0.32), (0.45, 0.62, 0.98)
    night_top, night_hor = (0.10, 0.05, 0.03), (0.16, 0.12, 0.12)
    grey = (0.62, 0.62, 0.60)
    day = min(max((alt + 4.0) / 30.0, 0.0), 1.0)
    sky_top = _mix(_mix(night_top, dusk_top, (alt + 12.0) / 14.0), day_top, day)
    sky_hor = _mix(_mix(night_hor, dusk_hor, (alt + 12.0) / 14.0), day_hor, day)
    sky_k = sun_brightness(alt) * (1.0 - 0.25 * precip)
    sky_top = _mix(sky_top, tuple(g * sky_k for g in grey), 0.9 * clouds)
    sky_hor = _mix(sky_hor, tuple(g * sky_k * 1.05 for g in grey), 0.8 * clouds)

    visibility = 6000.0 / (1.0 + 0.3 * w.cloudiness / 10.0) / (1.0 + w.precipitation / 12.0)
    return Look(
        weather=weather,
        daytime=daytime,
        sun_altitude=alt,
        sun_dir=sun_dir,
        light=light,  # type: ignore[arg-type]
        direct=max(0.0, math.sin(math.radians(alt))) ** 0.5 * (1.0 - 0.85 * clouds),
        contrast=1.0 - 0.25 * clouds - 0.15 * precip,
        saturation=1.0 - 0.35 * clouds - 0.2 * precip,
        visibility_m=visibility,
        haze=sky_hor,
        sky_top=sky_top,
        sky_horizon=sky_hor,
        wet=wet,
        rain=precip,
        wind=w.wind,
        night=night,
        lidar_dropout=LIDAR_DROPOUT_PER_PRECIP * w.precipitation,
        lidar_noise_m=LIDAR_BASE_NOISE_M + LIDAR_NOISE_PER_PRECIP_M * w.precipitation,
    )


def apply_haze(img: np.ndarray, depth: np.ndarray, look: Look) -> None:
    """Fade (N, 3) float ``img`` towards the haze colour with metric ``depth`` (N,), in place."""
    f = np.exp(depth * np.float32(-3.912 / look.visibility_m))  # transmittance
    img *= f[:, None]
    img += (1.0 - f)[:, None] * np.asarray(look.haze, np.float32)


def grade_matrix(look: Look) -> np.ndarray:
    """(3, 4) affine colour matrix on [0, 255] values: saturation about the pixel's
    grey, contrast about the scene's mid-tone (0.45 x the mean light)."""
    s, c = look.saturation, look.contrast
    pivot = 0.45 * float(np.mean(look.light))
    m = c * (s * np.eye(3) + (1.0 - s) / 3.0 * np.ones((3, 3)))
    return np.hstack([m * 255.0, np.full((3, 1), 255.0 * pivot * (1.0 - c))]).astype(np.float32)


def grade(img: np.ndarray, look: Look) -> np.ndarray:
    """Saturation and contrast of an (H, W, 3) float image in [0, 1]; returns uint8."""
    import cv2

    return cv2.convertScaleAbs(cv2.transform(img, grade_matrix(look)))


def add_rain(img: np.ndarray, look: Look, rng: np.random.Generator) -> None:
    """Draw seeded rain streaks onto an (H, W, 3) uint8 image (in place)."""
    if look.rain <= 0.0:
        return
    import cv2

    h, w = img.shape[:2]
    n = int(look.rain * 0.012 * h * w)
    if n == 0:
        return
    x0 = rng.uniform(0, w, n)
    y0 = rng.uniform(-0.2 * h, h, n)
    length = rng.uniform(0.04, 0.10, n) * h
    slant = 0.25 * look.wind + rng.normal(0.0, 0.03, n)
    pts = np.stack([x0, y0, x0 + slant * length, y0 + length], axis=1).astype(np.int32)
    overlay = img.copy()
    level = int(50 + 170 * min(1.0, max(look.light)))
    cv2.polylines(overlay, list(pts.reshape(-1, 2, 2)), False, (level, level, level), 1)
    cv2.addWeighted(overlay, 0.35, img, 0.65, 0.0, dst=img)
