"""SensorRig: exactly the declared sensors, CARLA-like rates, shared renders."""

from __future__ import annotations

import numpy as np
import pytest

from harness.sensors.rig import SensorRig
from harness.sensors.specs import SensorSpecError, default_interactionnet_sensors
from harness.sensors.synthetic import CAR, ego, state, street_map


def rig_with(extra=(), **kw):
    return SensorRig(default_interactionnet_sensors() + list(extra), street_map(), **kw)


def run(rig, n, dt=0.05):
    return [rig.render(state(ego(x=0.5 * k), [(1, CAR, 15 + 0.5 * k, -1.75, 0, 4.5, 1.9, 1.5)],
                             t=k * dt, frame=k)) for k in range(n)]


def test_builds_exactly_the_declared_sensors_with_carla_shapes():
    out = run(rig_with(), 1)[0]
    assert list(out) == ["rgb_left", "rgb_front", "rgb_right", "lidar", "gps", "imu", "speed"]
    assert out["rgb_front"][1].shape == (160, 320, 3) and out["rgb_front"][1].dtype == np.uint8
    assert out["lidar"][1].dtype == np.float32 and out["lidar"][1].shape[1] == 4
    assert out["gps"][1].shape == (3,) and out["imu"][1].shape == (7,)
    assert set(out["speed"][1]) == {"speed"}
    assert all(frame == 0 for frame, _ in out.values())


def test_lidar_at_10_hz_repeats_its_last_sweep_between_renders():
    frames = run(rig_with(), 5)
    lidar_frames = [o["lidar"][0] for o in frames]
    assert lidar_frames == [0, 0, 2, 2, 4]
    assert frames[1]["lidar"][1] is frames[0]["lidar"][1]
    assert not np.array_equal(frames[2]["lidar"][1], frames[0]["lidar"][1])  # the car moved
    assert [o["rgb_front"][0] for o in frames] == [0, 1, 2, 3, 4]
    sensor_tick = {"type": "sensor.camera.rgb", "id": "slow", "x": 1.3, "y": 0, "z": 2.3,
                   "roll": 0, "pitch": 0, "yaw": 0, "width": 64, "height": 32, "fov": 90,
                   "sensor_tick": 0.2}
    frames = run(rig_with([sensor_tick]), 6)
    assert [o["slow"][0] for o in frames] == [0, 0, 0, 0, 4, 4]


def test_outputs_are_read_only_and_a_rewind_renders_again():
    rig = rig_with()
    out = run(rig, 2)
    with pytest.raises(ValueError):
        out[1]["rgb_front"][1][0, 0, 0] = 1
    again = rig.render(state(ego(), t=0.0, frame=0))
    assert again["lidar"][0] == 0 and again["lidar"][1] is not out[0]["lidar"][1]


def test_cameras_at_one_pose_share_a_pixel_aligned_render():
    base = default_interactionnet_sensors()[1]
    decls = [base, dict(base, type="sensor.camera.semantic_segmentation", id="sem"),
             dict(base, type="sensor.camera.depth", id="depth")]
    rig = SensorRig(decls, street_map())
    assert len(rig._cams) == 1
    out = rig.render(state(ego(), [(1, CAR, 12, -1.75, 0, 4.5, 1.9, 1.5)]))
    rgb, sem, depth = out["rgb_front"][1], out["sem"][1], out["depth"][1]
    assert sem.shape == depth.shape == rgb.shape[:2] and depth.dtype == np.float32
    sky = sem == 13
    assert (depth[sky] == 1000.0).all() and (depth[~sky] < 1000.0).all()
    # RGB content agrees with the labels: sky is blue-dominant, road grey, the car not sky-blue
    b, g, r = (rgb[..., k].astype(int) for k in range(3))
    assert (b[sky] > r[sky]).mean() > 0.99
    road = sem == 7
    assert (np.abs(b[road] - r[road]) < 25).mean() > 0.95
    line = sem == 6
    assert rgb[line].mean() > rgb[road].mean() + 30


def test_same_seed_same_image_and_night_darker_than_noon():
    a = run(rig_with(weather="MidRain", daytime="Noon", seed=3), 1)[0]
    b = run(rig_with(weather="MidRain", daytime="Noon", seed=3), 1)[0]
    for sid in ("rgb_front", "lidar", "gps"):
        assert np.array_equal(a[sid][1], b[sid][1])
    night = run(rig_with(weather="MidRain", daytime="Night", seed=3), 1)[0]
    assert night["rgb_front"][1].mean() < 0.5 * a["rgb_front"][1].mean()
    clear = run(rig_with(weather="Clear", daytime="Noon", seed=3), 1)[0]
    assert len(a["lidar"][1]) < len(clear["lidar"][1])  # rain drops LiDAR points


def test_bad_weather_and_duplicate_parsed_specs_are_rejected():
    with pytest.raises(ValueError, match="unknown weather 'Foggy'"):
        SensorRig(default_interactionnet_sensors(), street_map(), "Foggy", "Noon")
    with pytest.raises(ValueError, match="unknown daytime"):
        SensorRig(default_interactionnet_sensors(), street_map(), "Clear", "Midnight")
    rig = rig_with()
    with pytest.raises(SensorSpecError, match="duplicate"):
        SensorRig([rig.specs[0], rig.specs[0]], street_map())


def test_real_town_with_the_world():
    """town01 with traffic: the full InteractionNet rig plus semantic cameras; LiDAR
    points agree with the semantic cameras' pixels (> 90 %, parallax included)."""
    from harness.sensors.projection import points_to_pixels
    from harness.world.config import WorldConfig
    from harness.world.control import VehicleControl
    from harness.world.towns import get_town
    from harness.world.world import World
    from routes.spec import RouteSpec

    m = get_town("town01")
    a, b = m.spawn_points[3], m.spawn_points[40]
    route = RouteSpec("t", "town01", ((float(a[0]), float(a[1])), (float(b[0]), float(b[1]))),
                      traffic_density=0.8, pedestrian_density=0.5)
    world = World(WorldConfig())
    st = world.reset(route, seed=1)
    decls = default_interactionnet_sensors()
    sems = [dict(d, type="sensor.camera.semantic_segmentation", id=d["id"].replace("rgb", "sem"))
            for d in decls[:3]]
    rig = SensorRig(decls + sems, world.map, "SoftRain", "Morning", seed=1)
    for _ in range(3):
        st = world.step(VehicleControl(throttle=0.5))
        out = rig.render(st)
    assert len(st.actors) > 0
    specs = {s.id: s for s in rig.specs}
    sweep = rig.lidar_sweep("lidar")
    agree = total = 0
    for sid in ("sem_left", "sem_front", "sem_right"):
        sem = out[sid][1]
        assert (sem == 7).any()  # road in every view
        pix, ok = points_to_pixels(sweep.points, specs["lidar"], specs[sid], 320, 160, 120)
        agree += int((sem[pix[ok, 1], pix[ok, 0]] == sweep.labels[ok]).sum())
        total += int(ok.sum())
    assert total > 3000 and agree / total > 0.9
    assert out["speed"][1]["speed"] == st.ego.speed
