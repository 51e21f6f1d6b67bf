"""Weather table and looks (harness/sensors/weather.py)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.sensors.weather import (
    SUN_ALTITUDE_DEG,
    WEATHER_TABLE,
    add_rain,
    make_look,
    sun_brightness,
)
from routes.spec import ALL_WEATHERS, DAYTIMES


def test_table_is_the_longest6_table():
    assert set(WEATHER_TABLE) == set(ALL_WEATHERS) and set(SUN_ALTITUDE_DEG) == set(DAYTIMES)
    hard = WEATHER_TABLE["HardRain"]
    assert (hard.cloudiness, hard.precipitation, hard.deposits, hard.wind) == (90, 60, 100, 1.0)
    assert SUN_ALTITUDE_DEG["Night"] == -80 and SUN_ALTITUDE_DEG["Noon"] == 75


@pytest.mark.parametrize("weather", ALL_WEATHERS)
def test_every_combination_has_a_sane_look(weather):
    looks = [make_look(weather, d, 0) for d in DAYTIMES]
    light = [max(lk.light) for lk in looks]
    order = np.argsort([SUN_ALTITUDE_DEG[d] for d in DAYTIMES])
    assert np.all(np.diff(np.array(light)[order]) > 0)  # brighter with a higher sun
    for lk in looks:
        assert 0 < lk.visibility_m and 0 < lk.contrast <= 1 and 0 <= lk.lidar_dropout < 1
        assert lk.night == (lk.daytime == "Night")


def test_lidar_noise_and_dropout_grow_with_precipitation():
    ws = sorted(WEATHER_TABLE.values(), key=lambda w: w.precipitation)
    drops = [make_look(w.name, "Noon").lidar_dropout for w in ws]
    noise = [make_look(w.name, "Noon").lidar_noise_m for w in ws]
    assert drops == sorted(drops) and noise == sorted(noise)
    assert make_look("Clear", "Noon").lidar_dropout == 0.0
    assert make_look("HardRain", "Noon").lidar_dropout == pytest.approx(0.24)


def test_rain_streaks_are_seeded():
    look = make_look("HardRain", "Noon")
    imgs = []
    for seed in (1, 1, 2):
        img = np.full((80, 160, 3), 90, np.uint8)
        add_rain(img, look, np.random.default_rng(seed))
        imgs.append(img)
    assert np.array_equal(imgs[0], imgs[1]) and not np.array_equal(imgs[0], imgs[2])
    dry = np.full((80, 160, 3), 90, np.uint8)
    add_rain(dry, make_look("Wet", "Noon"), np.random.default_rng(1))
    assert (dry == 90).all()


def test_sun_brightness_range():
    assert sun_brightness(-80) == pytest.approx(0.12)
    assert sun_brightness(75) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="unknown weather"):
        make_look("Snow", "Noon")
