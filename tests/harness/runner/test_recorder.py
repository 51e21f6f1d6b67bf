"""The route recorder and the Fig. 5 frame composer: readable videos, analytic BEV placement,
banners, and nothing half-written after errors."""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import cv2
import numpy as np
import pytest

from harness.runner import recorder as recorder_mod
from harness.runner.bev_canvas import (
    PAPER_PALETTE,
    BevPainter,
    BevView,
    StaticMap,
    world_to_bev,
)
from harness.runner.recorder import (
    CODECS,
    SMALL_LAYOUT,
    FrameLayout,
    RouteRecorder,
    camera_images,
    compose_frame,
    describe_event,
    trajectory_xy,
)
from harness.world.layout import LightState
from harness.world.state import ActorClass, ActorTable, EgoState, WorldState
from harness.world.towns import get_town
from metrics.records import ActorKind, Event, EventKind

TOWN = "town01"
EGO_XY = (144.25, -1.75)  # town01 spawn point 0, on a lane


def _bgr(rgb) -> np.ndarray:
    return np.array(rgb[::-1], np.int64)


def _close(px, rgb, tol: int = 12) -> bool:
    return bool(np.abs(np.asarray(px, np.int64) - _bgr(rgb)).max() <= tol)


def _ego(x=EGO_XY[0], y=EGO_XY[1], yaw=0.0, speed=5.0) -> EgoState:
    return EgoState(x, y, 0.75, yaw, speed, 0.0, 0.0, 0.0, 0.0, 4.9, 2.1, 1.5, None)


def _actors(rows) -> ActorTable:
    """rows: (id, cls, x, y, yaw) with a 4.5 x 2.0 box."""
    if not rows:
        return ActorTable.empty()
    a = np.array(rows, np.float64)
    n = len(rows)
    return ActorTable(a[:, 0].astype(np.int64), a[:, 1].astype(np.int8), a[:, 2], a[:, 3],
                      np.full(n, 0.75), a[:, 4], np.zeros(n), np.zeros(n), np.zeros(n),
                      np.full(n, 4.5), np.full(n, 2.0), np.full(n, 1.5))


def _state(t=1.0, frame=20, ego=None, actors=()) -> WorldState:
    return WorldState(t, frame, ego or _ego(), _actors(list(actors)), {}, (), TOWN)


@pytest.fixture(scope="module")
def painter_map():
    m = get_town(TOWN)
    return m, StaticMap(m)


def _read(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    return frames


def _files(d: Path) -> list[str]:
    return sorted(p.name for p in d.iterdir())


def test_mp4v_writer_works_in_this_opencv_build(tmp_path):
    fourcc, ext = CODECS[0]
    assert (fourcc, ext) == ("mp4v", ".mp4")
    w = cv2.VideoWriter(str(tmp_path / f"a{ext}"), cv2.VideoWriter_fourcc(*fourcc), 20, (32, 32))
    assert w.isOpened()
    w.release()


def test_world_to_bev_matches_the_hand_worked_transform():
    view = BevView(200, 100, 50.0)  # 2 px/m, ego at (100, 50)
    # Ego at the origin facing north (+y): 10 m north is straight up, 5 m west is to its left.
    uv = world_to_bev(np.array([[0.0, 10.0], [-5.0, 0.0], [3.0, -4.0]]), 0.0, 0.0,
                      math.pi / 2, view)
    np.testing.assert_allclose(uv, [[100, 30], [90, 50], [106, 58]], atol=1e-9)


def test_ego_is_drawn_at_the_centre_facing_up(painter_map):
    _, static = painter_map
    view = BevView(240, 160, 40.0)  # 4 px/m
    for yaw in (0.0, 0.7, -2.5):  # the ego always faces up, whatever its world yaw
        img = BevPainter(static, view).draw(_state(ego=_ego(yaw=yaw)))
        cx, cy, ppm = 120, 80, view.ppm
        front = tuple(int(q * 0.55) for q in PAPER_PALETTE.ego)
        assert _close(img[cy + int(1.6 * ppm), cx], PAPER_PALETTE.ego)  # rear half: body
        assert _close(img[cy, cx + int(0.6 * ppm)], PAPER_PALETTE.ego)
        assert _close(img[cy - int(2.0 * ppm), cx], front)  # front quarter: heading marker
        for du, dv in ((int(2.0 * ppm), 0), (0, int(3.2 * ppm)), (0, -int(3.2 * ppm))):
            assert not _close(img[cy + dv, cx + du], PAPER_PALETTE.ego)  # outside the box
            assert not _close(img[cy + dv, cx + du], front)


def test_trajectories_land_where_the_transform_says(painter_map):
    _, static = painter_map
    view = BevView(240, 240, 60.0)  # 4 px/m
    yaw = 0.4
    c, s = math.cos(yaw), math.sin(yaw)

    def world(fwd, left):
        return EGO_XY[0] + fwd * c - left * s, EGO_XY[1] + fwd * s + left * c

    other = world(14.0, -8.0)  # an actor 14 m ahead, 8 m to the right
    pred_pt, plan_pt = world(20.0, -12.0), world(0.0, 10.0)
    state = _state(ego=_ego(yaw=yaw), actors=[(7, int(ActorClass.VEHICLE), *other, yaw)])
    predictions = {7: (np.array([1.5, 2.0]), np.array([world(17.0, -10.0), pred_pt]))}
    img = BevPainter(static, view).draw(state, plan=np.array([world(0.0, 5.0), plan_pt]),
                                        predictions={7: trajectory_xy(predictions[7])})
    u, v = 120 - (-12.0) * view.ppm, 120 - 20.0 * view.ppm
    assert _close(img[int(round(v)), int(round(u))], PAPER_PALETTE.prediction)
    u, v = 120 - 10.0 * view.ppm, 120.0
    assert _close(img[int(round(v)), int(round(u))], PAPER_PALETTE.plan)
    u, v = 120 + 8.0 * view.ppm, 120 - 14.0 * view.ppm + 1.0 * view.ppm  # behind its centre
    assert _close(img[int(round(v)), int(round(u))], PAPER_PALETTE.vehicle)


def test_signals_and_pedestrians(painter_map):
    m, static = painter_map
    light = m.traffic_lights[0]
    (x0, y0), (x1, y1) = light.stop_lines[0].start, light.stop_lines[0].end
    mid = ((x0 + x1) / 2, (y0 + y1) / 2)
    view = BevView(240, 240, 60.0)
    ego = _ego(x=mid[0] + 8.0, y=mid[1], yaw=0.0)  # the stop line is 8 m behind the ego
    ped = (5, int(ActorClass.PEDESTRIAN), ego.x + 10.0, ego.y, 0.0)  # 10 m ahead
    for st, colour in ((LightState.RED, PAPER_PALETTE.light_red),
                       (LightState.GREEN, PAPER_PALETTE.light_green)):
        state = WorldState(1.0, 20, ego, _actors([ped]), {light.id: st}, (), TOWN)
        img = BevPainter(static, view).draw(state)
        assert _close(img[int(120 + 8.0 * view.ppm), 120], colour)
        assert _close(img[int(120 - 10.0 * view.ppm), 120], PAPER_PALETTE.pedestrian)


def test_trajectory_formats():
    xy = np.array([[1.0, 2.0], [3.0, 4.0]])
    times = np.array([0.5, 1.0])
    for value in (xy, (times, xy), (xy, times), [times, xy], xy.tolist()):
        np.testing.assert_array_equal(trajectory_xy(value), xy)
    assert trajectory_xy(np.zeros(3)) is None
    assert trajectory_xy((np.zeros(2), np.zeros((2, 3)))) is None
    assert trajectory_xy("junk") is None and trajectory_xy({"a": 1}) is None


def test_event_descriptions_cover_every_kind():
    def ev(kind, oid=None, value=None):
        return Event(kind, 1.0, (0.0, 0.0, 0.0), oid, None, value)

    assert describe_event(ev(EventKind.COLLISION_VEHICLE, 12)) == "collision: vehicle 12"
    assert describe_event(ev(EventKind.RED_LIGHT, 3)) == "red light 3"
    assert describe_event(ev(EventKind.STOP, 5)) == "stop sign 5"
    assert describe_event(ev(EventKind.OUTSIDE_ROUTE_LANES, value=4.25)) == \
        "outside route lanes 4.2 %"
    for kind in EventKind:
        assert describe_event(ev(kind)), kind


def test_an_event_shows_a_banner_for_banner_s(painter_map):
    m, _ = painter_map
    layout = FrameLayout(width=320, height=200, camera_height=0, banner_s=2.0)
    ev = Event(EventKind.COLLISION_VEHICLE, 9.0, (EGO_XY[0], EGO_XY[1], 0.0), 12,
               ActorKind.VEHICLE)
    banner_bgr = np.array([30, 30, 200])

    def banner_pixels(t):
        f = compose_frame(_state(t=t), m, events=[ev], layout=layout)
        assert f.shape == (200, 320, 3) and f.dtype == np.uint8
        return int((np.abs(f[:30].astype(int) - banner_bgr).max(axis=2) == 0).sum())

    assert banner_pixels(9.5) > 200  # within 2 s of the event
    assert banner_pixels(11.5) == 0  # gone after 2 s
    assert banner_pixels(8.0) == 0  # not before it happened


def test_input_cameras_are_shown_left_to_right(painter_map):
    m, _ = painter_map
    layout = SMALL_LAYOUT  # 3 cells of 128 x 64
    solid = {name: np.full((32, 64, 3), bgr, np.uint8) for name, bgr in
             (("rgb_right", (0, 0, 255)), ("rgb_front", (0, 255, 0)), ("rgb_left", (255, 0, 0)))}
    input_data = {k: (20, v) for k, v in solid.items()}
    input_data["sem_front"] = (20, np.zeros((32, 64), np.uint8))  # not an RGB image
    input_data["speed"] = (20, {"speed": 5.0})
    cams = camera_images(input_data)
    assert [k for k, _ in cams] == ["rgb_left", "rgb_front", "rgb_right"]
    f = compose_frame(_state(), m, cameras=cams, layout=layout)
    assert f.shape == (layout.height, layout.width, 3)
    for k, bgr in enumerate(((255, 0, 0), (0, 255, 0), (0, 0, 255))):
        assert tuple(f[48, 128 * k + 64]) == bgr
    assert _close(f[64 + (256 - 64) // 2 + 2, 192], PAPER_PALETTE.ego)  # BEV below the strip


def test_recording_a_real_world_route_is_a_readable_video(tmp_path):
    from harness.world.control import VehicleControl
    from harness.world.world import World
    from routes.spec import RouteSpec

    world = World()
    x, y = EGO_XY
    state = world.reset(RouteSpec("0", TOWN, ((x, y), (x + 120.0, y)), traffic_density=0.3,
                                  pedestrian_density=0.3), seed=0)
    path = tmp_path / "videos" / "0_rep0.mp4"
    rec = RouteRecorder(path, fps=20, town_map=world.map, route=world.route, size=(384, 256))
    for k in range(5):
        plan = np.array([[state.ego.x + 2.0 * i, state.ego.y] for i in range(1, 6)])
        rec.add(state, None, None, plan, [], route_completion=float(k))
        state = world.step(VehicleControl(throttle=0.5))
    assert not path.exists()  # only the hidden partial file while recording
    assert rec.close() == path
    assert _files(path.parent) == ["0_rep0.mp4"]
    frames = _read(path)
    assert len(frames) == 5 and frames[0].shape == (256, 384, 3)
    assert frames[0][: rec.layout.camera_height].mean() > 20  # rendered default cameras


def test_close_after_an_exception_keeps_a_valid_video_and_no_partial_file(tmp_path):
    path = tmp_path / "r.mp4"
    with pytest.raises(RuntimeError, match="agent exploded"):
        with RouteRecorder(path, town_map=get_town(TOWN), layout=SMALL_LAYOUT,
                           render_cameras=False) as rec:
            for k in range(3):
                rec.add(_state(t=0.05 * k, frame=k))
            raise RuntimeError("agent exploded")
    assert _files(tmp_path) == ["r.mp4"]
    assert len(_read(path)) == 3
    with pytest.raises(RuntimeError, match="closed"):
        rec.add(_state())


def test_a_failing_add_then_close_leaves_only_finished_frames(tmp_path, monkeypatch):
    rec = RouteRecorder(tmp_path / "r.mp4", town_map=get_town(TOWN), layout=SMALL_LAYOUT,
                        render_cameras=False)
    rec.add(_state(), plan=np.zeros(3), predictions={4: "junk"})  # bad shapes: not drawn
    rec.add(_state())

    def boom(*args, **kwargs):
        raise MemoryError("no frame")

    monkeypatch.setattr(recorder_mod, "compose_frame", boom)
    with pytest.raises(MemoryError):
        rec.add(_state())
    rec.close()
    assert _files(tmp_path) == ["r.mp4"] and len(_read(tmp_path / "r.mp4")) == 2


def test_abort_and_empty_recordings_leave_nothing(tmp_path):
    rec = RouteRecorder(tmp_path / "a.mp4", town_map=get_town(TOWN), layout=SMALL_LAYOUT,
                        render_cameras=False)
    rec.add(_state())
    assert any(n.endswith(".partial.mp4") for n in _files(tmp_path))
    rec.abort()
    assert rec.close() is None and _files(tmp_path) == []
    assert RouteRecorder(tmp_path / "b.mp4").close() is None and _files(tmp_path) == []


def test_stride_keeps_every_event(tmp_path):
    rec = RouteRecorder(tmp_path / "s.mp4", town_map=get_town(TOWN), layout=SMALL_LAYOUT,
                        render_cameras=False, stride=2)
    ev = Event(EventKind.RED_LIGHT, 0.05, (0.0, 0.0, 0.0), 3)
    for k in range(6):
        rec.add(_state(t=0.05 * k, frame=k), events=[ev] if k == 1 else [])
    rec.close()
    assert rec.frames_written == 3 and len(_read(tmp_path / "s.mp4")) == 3
    assert rec.events == [ev]


def test_falls_back_to_mjpg_avi_with_a_warning(tmp_path, monkeypatch):
    monkeypatch.setattr(recorder_mod, "CODECS", (("XXXX", ".mp4"), ("MJPG", ".avi")))
    rec = RouteRecorder(tmp_path / "f.mp4", town_map=get_town(TOWN), layout=SMALL_LAYOUT,
                        render_cameras=False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        rec.add(_state())
    assert any("MJPG" in str(w.message) and issubclass(w.category, RuntimeWarning)
               for w in caught)
    assert rec.close() == tmp_path / "f.avi"
    assert _files(tmp_path) == ["f.avi"] and len(_read(tmp_path / "f.avi")) == 1


def test_layout_rejects_odd_sizes():
    with pytest.raises(ValueError, match="even"):
        FrameLayout(width=321, height=200)
    lay = FrameLayout.sized(960, 640)
    assert lay.camera_height == 160 and lay.camera_height % 2 == 0
