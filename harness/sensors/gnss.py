"""GNSS: latitude, longitude, altitude as CARLA's ``sensor.other.gnss`` gives them.

CARLA converts a location to geodetic coordinates with a spherical Mercator
projection around the map's OpenDRIVE geo-reference (the leaderboard's
``_location_to_gps`` is the same formula; CARLA's towns and the leaderboard's
fallback use ``lat_0 = 42``, ``lon_0 = 2``). CARLA's y axis is our world -y.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from harness.sensors.specs import GnssParams, SensorSpec
from harness.world.state import EgoState

EARTH_RADIUS_EQUA_M = 6378137.0
"""Equatorial radius used by CARLA's geo conversion, m."""


@dataclass(frozen=True)
class GeoReference:
    """The geodetic point of the world origin, degrees; ``alt`` m."""

    lat: float = 42.0
    lon: float = 2.0
    alt: float = 0.0


DEFAULT_GEO_REFERENCE = GeoReference()


def world_to_gnss(x: float, y: float, z: float, ref: GeoReference = DEFAULT_GEO_REFERENCE
                  ) -> tuple[float, float, float]:
    """World point (m, right-handed) -> (lat deg, lon deg, alt m)."""
    scale = math.cos(math.radians(ref.lat))
    mx = scale * math.radians(ref.lon) * EARTH_RADIUS_EQUA_M + x
    my = scale * EARTH_RADIUS_EQUA_M * math.log(math.tan(math.radians(90.0 + ref.lat) / 2.0)) + y
    lon = math.degrees(mx / (EARTH_RADIUS_EQUA_M * scale))
    lat = 360.0 * math.atan(math.exp(my / (EARTH_RADIUS_EQUA_M * scale))) / math.pi - 90.0
    return lat, lon, z + ref.alt


def gnss_to_world(lat: float, lon: float, alt: float, ref: GeoReference = DEFAULT_GEO_REFERENCE
                  ) -> tuple[float, float, float]:
    """Inverse of :func:`world_to_gnss`."""
    scale = math.cos(math.radians(ref.lat))
    mx0 = scale * math.radians(ref.lon) * EARTH_RADIUS_EQUA_M
    my0 = scale * EARTH_RADIUS_EQUA_M * math.log(math.tan(math.radians(90.0 + ref.lat) / 2.0))
    mx = math.radians(lon) * EARTH_RADIUS_EQUA_M * scale
    my = scale * EARTH_RADIUS_EQUA_M * math.log(math.tan(math.radians(90.0 + lat) / 2.0))
    return mx - mx0, my - my0, alt - ref.alt


def read_gnss(spec: SensorSpec, ego: EgoState, rng: np.random.Generator | None = None,
              ref: GeoReference = DEFAULT_GEO_REFERENCE) -> np.ndarray:
    """(3,) float64 [lat, lon, alt] of the sensor's mounting point, with the
    declared noise (std and bias per axis) when ``rng`` is given."""
    c, s = math.cos(ego.yaw), math.sin(ego.yaw)
    x = ego.x + c * spec.x + s * spec.y
    y = ego.y + s * spec.x - c * spec.y
    out = np.array(world_to_gnss(x, y, spec.z, ref))
    p = spec.gnss or GnssParams()
    out += (p.noise_lat_bias, p.noise_lon_bias, p.noise_alt_bias)
    std = np.array([p.noise_lat_stddev, p.noise_lon_stddev, p.noise_alt_stddev])
    if rng is not None and std.any():
        out += rng.normal(0.0, 1.0, 3) * std
    return out
