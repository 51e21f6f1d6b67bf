"""GNSS on a scripted motion (harness/sensors/gnss.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.sensors.gnss import (
    EARTH_RADIUS_EQUA_M,
    GeoReference,
    gnss_to_world,
    read_gnss,
    world_to_gnss,
)
from harness.sensors.specs import parse_sensor_spec
from harness.sensors.synthetic import ego

GNSS = parse_sensor_spec({"type": "sensor.other.gnss", "id": "gps", "x": 0, "y": 0, "z": 2.4,
                          "roll": 0, "pitch": 0, "yaw": 0})


def test_origin_is_the_geo_reference():
    assert world_to_gnss(0, 0, 0) == pytest.approx((42.0, 2.0, 0.0))
    assert world_to_gnss(0, 0, 0, GeoReference(10.0, 20.0, 5.0)) == pytest.approx((10, 20, 5))


def test_driving_east_then_north():
    """100 m east raises the longitude by 100 / (R cos(lat0)) rad; north raises the latitude."""
    lon_rate = math.degrees(1.0 / (EARTH_RADIUS_EQUA_M * math.cos(math.radians(42.0))))
    track = [read_gnss(GNSS, ego(x=10.0 * k, y=0.0, yaw=0.0)) for k in range(11)]
    lons = np.array([g[1] for g in track])
    assert np.allclose(np.diff(lons), 10.0 * lon_rate, rtol=1e-9)
    assert all(g[0] == pytest.approx(42.0) for g in track)
    assert track[0][2] == pytest.approx(2.4)  # altitude of the mounting point
    north = read_gnss(GNSS, ego(x=0.0, y=100.0, yaw=math.pi / 2))
    assert north[0] > 42.0 and north[1] == pytest.approx(2.0)
    # mercator: 100 m north is about 100 / 111 km of latitude at 42 deg
    assert (north[0] - 42.0) * 111_000 == pytest.approx(100.0, rel=0.01)


def test_inverse_and_mounting_offset():
    for x, y in ((0.0, 0.0), (250.0, -130.0), (-1000.0, 2000.0)):
        lat, lon, alt = world_to_gnss(x, y, 1.0)
        assert gnss_to_world(lat, lon, alt) == pytest.approx((x, y, 1.0), abs=1e-6)
    fwd = parse_sensor_spec(dict(type="sensor.other.gnss", id="g", x=2.0, y=1.0, z=0, roll=0,
                                 pitch=0, yaw=0))
    lat, lon, _ = read_gnss(fwd, ego(0.0, 0.0, math.pi / 2))  # facing north: ahead = +y, right = +x
    assert gnss_to_world(lat, lon, 0.0)[:2] == pytest.approx((1.0, 2.0), abs=1e-6)


def test_noise_is_seeded_and_has_the_declared_size():
    noisy = parse_sensor_spec(dict(type="sensor.other.gnss", id="g", x=0, y=0, z=0, roll=0,
                                   pitch=0, yaw=0, noise_lat_stddev=1e-5, noise_lat_bias=1e-4))
    e = ego(0.0, 0.0, 0.0)
    a = [read_gnss(noisy, e, np.random.default_rng(k)) for k in range(400)]
    b = read_gnss(noisy, e, np.random.default_rng(0))
    assert np.array_equal(a[0], b)
    lat = np.array([g[0] for g in a]) - 42.0
    assert lat.mean() == pytest.approx(1e-4, abs=3e-6)
    assert lat.std() == pytest.approx(1e-5, rel=0.15)
    assert np.allclose([g[1] for g in a], 2.0)
