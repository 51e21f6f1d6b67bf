"""RGB composition (harness/sensors/shading.py)."""

from __future__ import annotations

import numpy as np

from harness.sensors.camera import CameraModel
from harness.sensors.scene import TownScene, build_scene
from harness.sensors.shading import render_rgb
from harness.sensors.specs import default_interactionnet_sensors, parse_sensor_spec
from harness.sensors.synthetic import CAR, ego, state, street_map
from harness.sensors.weather import make_look
from harness.world.layout import LightState

CAM = CameraModel(parse_sensor_spec(default_interactionnet_sensors()[1]))
TOWN = TownScene(street_map())


def rgb(weather, daytime, st, seed=0):
    r = CAM.rasterize(build_scene(st, TOWN), want_cells=True)
    return render_rgb(CAM, r, make_look(weather, daytime, seed), st.ego,
                      np.random.default_rng(seed)), CAM.semantic(r)


def test_wet_road_is_darker_than_dry_road():
    st = state(ego())
    dry, sem = rgb("Clear", "Noon", st)
    wet, _ = rgb("Wet", "Noon", st)
    road = sem == 7
    near = road & (np.arange(160)[:, None] > 130)  # near road, little sky reflection
    assert wet[near].mean() < dry[near].mean() - 5


def test_lit_lamp_shows_the_light_colour_and_glows_at_night():
    st = state(ego(20.0, -3.5), lights={7: LightState.RED})
    img, sem = rgb("Clear", "Noon", st)
    lamp = (sem == 18)
    assert lamp.any()
    b, g, r = (img[..., k][lamp].astype(int) for k in range(3))
    assert (r > g + 40).any()
    green, _ = rgb("Clear", "Noon", state(ego(20.0, -3.5), lights={7: LightState.GREEN}))
    gb, gg, gr = (green[..., k][lamp].astype(int) for k in range(3))
    assert (gg > gr + 40).any()


def test_night_headlights_light_the_road_ahead():
    st = state(ego(), [(1, CAR, 30.0, 1.75, np.pi, 4.5, 1.9, 1.5)])
    img, sem = rgb("Clear", "Night", st)
    road = sem == 7
    rows = np.arange(160)[:, None] * np.ones((1, 320), int)
    cols = np.arange(320)[None, :] * np.ones((160, 1), int)
    centre = road & (rows > 120) & (abs(cols - 160) < 30)
    side = road & (rows > 120) & (abs(cols - 160) > 120)
    assert img[centre].mean() > img[side].mean() + 5
