"""Per-route video of ``ib-eval --record``, and the Fig. 5 frame composer.

A frame (the paper's Fig. 5): the RGB cameras side by side on top, below them an
ego-centred BEV (:mod:`harness.runner.bev_canvas`) with the map, the signals, the actors,
the ego's planned trajectory and the agent's predicted trajectories of other vehicles; a
banner names each infraction for ``banner_s`` seconds after it happens, and a status
line gives time, speed, route completion and the running infraction count.

Wiring into an episode loop::

    rec = RouteRecorder(path, fps=20, town_map=world.map, route=world.route)
    rec.add(state, input_data, predictions, plan, events)      # every tick
    rec.close()                                                 # in a finally

Files are written to a hidden ``.<name>.partial<ext>`` beside ``path`` and renamed into
place by :meth:`RouteRecorder.close` after the writer is released, so a file under the
final name is always a finalised video; :meth:`RouteRecorder.abort` removes the partial
file instead.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from harness.runner.bev_canvas import (
    PAPER_PALETTE,
    BevPainter,
    BevPalette,
    BevView,
    Marker,
    StaticMap,
    trajectory_xy,
)
from harness.world.layout import DenseRoute
from harness.world.state import WorldState
from metrics.records import Event, EventKind

CODECS: tuple[tuple[str, str], ...] = (("mp4v", ".mp4"), ("MJPG", ".avi"))
"""(fourcc, file extension) tried in order; ``mp4v`` works in opencv-python-headless 5.1
(checked by tests/harness/runner/test_recorder.py), MJPG/AVI is the fallback."""


@dataclass(frozen=True)
class FrameLayout:
    """The size and look of a frame.

    Attributes:
        width, height: frame size, px (even: MPEG-4 needs even sizes).
        camera_height: height of the camera strip, px, when cameras are shown; the BEV
            gets the rest of the height (all of it when there are no cameras).
        bev_range_m: metres from the BEV's bottom edge to its top edge.
        banner_s: how long an infraction stays in the banner, simulation s.
        font_scale: OpenCV Hershey font scale of the banner and status text.
        draw_route: whether the dense route is drawn as a thin line.
    """

    width: int = 960
    height: int = 640
    camera_height: int = 160
    bev_range_m: float = 80.0
    banner_s: float = 2.0
    font_scale: float = 0.5
    draw_route: bool = True

    def __post_init__(self) -> None:
        if self.width % 2 or self.height % 2 or self.width < 16 or self.height < 16:
            raise ValueError(f"FrameLayout: width and height must be even and >= 16 px, "
                             f"got {self.width} x {self.height}")
        if not 0 <= self.camera_height <= self.height - 16:
            raise ValueError(f"FrameLayout: camera_height {self.camera_height} must leave "
                             f"at least 16 px of BEV in a {self.height} px frame")

    @classmethod
    def sized(cls, width: int, height: int, **kw: Any) -> FrameLayout:
        """A layout of ``width`` x ``height`` whose camera strip fits three 2:1 images
        (text scaled with the width, 0.5 at 960 px)."""
        cam = 2 * int(round(width / 12))  # width / 3 wide, half as high, even
        kw.setdefault("font_scale", max(0.3, 0.5 * width / 960))
        return cls(width=width, height=height, camera_height=min(cam, height // 2), **kw)


FIG5_LAYOUT = FrameLayout()
"""960 x 640: three 320 x 160 cameras over a 960 x 480 BEV of 80 m (6 px/m)."""
SMALL_LAYOUT = FrameLayout(width=384, height=256, camera_height=64, font_scale=0.35)
"""384 x 256: cheap frames for tests and long suites."""


def _fmt(e: Event, word: str) -> str:
    return word if e.other_id is None else f"{word} {e.other_id}"


_DESCRIBE: dict[EventKind, Callable[[Event], str]] = {
    # Short forms of the messages of CARLA's criteria (scenario_runner
    # srunner/scenariomanager/scenarioatomics/atomic_criteria.py).
    EventKind.COLLISION_VEHICLE: lambda e: _fmt(e, "collision: vehicle"),
    EventKind.COLLISION_PEDESTRIAN: lambda e: _fmt(e, "collision: pedestrian"),
    EventKind.COLLISION_LAYOUT: lambda e: _fmt(e, "collision: layout"),
    EventKind.RED_LIGHT: lambda e: _fmt(e, "red light"),
    EventKind.STOP: lambda e: _fmt(e, "stop sign"),
    EventKind.OUTSIDE_ROUTE_LANES: lambda e: "outside route lanes"
    + ("" if e.value is None else f" {e.value:.1f} %"),
    EventKind.ROUTE_DEVIATION: lambda e: "route deviation",
    EventKind.VEHICLE_BLOCKED: lambda e: "agent blocked",
    EventKind.ROUTE_TIMEOUT: lambda e: "route timeout",
    EventKind.MIN_SPEED: lambda e: "min speed" + ("" if e.value is None else f" {e.value:.0f} %"),
    EventKind.SCENARIO_TIMEOUT: lambda e: "scenario timeout",
    EventKind.YIELD_EMERGENCY: lambda e: "did not yield to emergency vehicle",
}


def describe_event(event: Event) -> str:
    """The banner text of an event, e.g. ``"collision: vehicle 12"``, ``"red light 3"``."""
    return _DESCRIBE[event.kind](event)


_ORDER = ("left", "front", "center", "centre", "right", "rear", "back")


def camera_images(input_data: Mapping[str, Any] | None,
                  ids: Sequence[str] | None = None) -> list[tuple[str, np.ndarray]]:
    """The RGB images (H, W, 3) uint8 of ``input_data`` (``{id: (frame, data)}``).

    Given ``ids``, those sensors in that order; otherwise every RGB-shaped entry, ordered
    left / front / right by the words in their ids (declaration order otherwise).
    """
    if not input_data:
        return []

    def image(v: Any) -> np.ndarray | None:
        data = v[1] if isinstance(v, tuple) and len(v) == 2 else v
        ok = isinstance(data, np.ndarray) and data.ndim == 3 and data.shape[2] == 3
        return data if ok and data.dtype == np.uint8 else None

    if ids is not None:
        found = [(i, image(input_data[i])) for i in ids if i in input_data]
    else:
        found = [(k, image(v)) for k, v in input_data.items()]
    found = [(k, im) for k, im in found if im is not None]
    if ids is None:
        rank = lambda k: next((j for j, w in enumerate(_ORDER) if w in k.lower()), 3)  # noqa: E731
        found.sort(key=lambda kv: rank(kv[0]))  # stable: declaration order within a rank
    return found


def _text_box(text: str, scale: float) -> tuple[int, int, int, int, int]:
    """(width, height, text height, baseline, padding) of a text box, px."""
    th = max(1, int(round(scale * 2)))
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, th)
    pad = max(2, int(round(h * 0.3)))
    return w + 2 * pad, h + base + 2 * pad, h, base, pad


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float,
          colour=(255, 255, 255), bg=(0, 0, 0)) -> int:
    """Draw ``text`` with its top-left at ``org`` on a filled box; returns the box height."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    th = max(1, int(round(scale * 2)))
    _, _, h, base, pad = _text_box(text, scale)
    w = _text_box(text, scale)[0] - 2 * pad
    x, y = org
    cv2.rectangle(img, (x, y), (x + w + 2 * pad, y + h + base + 2 * pad), bg, -1)
    cv2.putText(img, text, (x + pad, y + pad + h), font, scale, colour, th, cv2.LINE_AA)
    return h + base + 2 * pad


def _camera_strip(cams: Sequence[tuple[str, np.ndarray]], width: int, height: int,
                  scale: float) -> np.ndarray:
    strip = np.zeros((height, width, 3), np.uint8)
    n = len(cams)
    for k, (name, im) in enumerate(cams):
        x0, x1 = k * width // n, (k + 1) * width // n
        cw = x1 - x0
        f = min(cw / im.shape[1], height / im.shape[0])
        w, h = max(1, int(round(im.shape[1] * f))), max(1, int(round(im.shape[0] * f)))
        small = cv2.resize(im, (w, h), interpolation=cv2.INTER_AREA if f < 1 else
                           cv2.INTER_LINEAR)
        ox, oy = x0 + (cw - w) // 2, (height - h) // 2
        strip[oy:oy + h, ox:ox + w] = small
        _text(strip, name, (x0 + 2, 2), scale * 0.7, bg=(40, 40, 40))
    return strip


def compose_frame(state: WorldState, town: StaticMap | Any, *,
                  cameras: Sequence[tuple[str, np.ndarray]] = (),
                  route: DenseRoute | None = None, plan: np.ndarray | None = None,
                  predictions: Mapping[int, Any] | None = None, events: Sequence[Event] = (),
                  route_completion: float | None = None,
                  layout: FrameLayout = FIG5_LAYOUT,
                  palette: BevPalette = PAPER_PALETTE) -> np.ndarray:
    """One Fig. 5 frame: (layout.height, layout.width, 3) uint8 **BGR** (``cv2.imwrite``-ready).

    Args:
        state: the world after the tick.
        town: the town map, or its :class:`StaticMap` (prepared once: pass that to draw
            many frames).
        cameras: (name, (H, W, 3) uint8 BGR image) pairs, left to right (see
            :func:`camera_images`); none: the BEV takes the whole frame.
        route: the dense route (drawn as a thin line when ``layout.draw_route``).
        plan: (T, 2) the ego's planned world positions, m.
        predictions: actor id -> predicted trajectory (see :func:`trajectory_xy`). A plan
            or prediction of another shape is not drawn (an agent's bad output never
            stops the recording).
        events: every event of the route so far; those of the last ``layout.banner_s``
            seconds are in the banner and ringed on the BEV, all are counted.
        route_completion: RC in %, shown in the status line when given.
        layout, palette: size and colours.
    """
    cam_h = layout.camera_height if cameras else 0
    view = BevView(layout.width, layout.height - cam_h, layout.bev_range_m)
    painter = BevPainter(town if isinstance(town, StaticMap) else StaticMap(town), view, palette)
    recent = [e for e in events if 0.0 <= state.t - e.t <= layout.banner_s]
    preds = {}
    for aid, value in (predictions or {}).items():
        xy = trajectory_xy(value)
        if xy is not None:
            preds[int(aid)] = xy
    bev = painter.draw(
        state, route_xy=route.points if route is not None and layout.draw_route else None,
        plan=None if plan is None else trajectory_xy(plan),
        predictions=preds, markers=[Marker((e.location[0], e.location[1])) for e in recent])
    s = layout.font_scale
    y = 4
    for e in recent[-3:]:
        y += _text(bev, f"{describe_event(e)}  (t {e.t:.1f} s)", (4, y), s * 1.2,
                   bg=(30, 30, 200)) + 2
    status = f"t {state.t:6.2f} s   {state.ego.speed * 3.6:5.1f} km/h"
    if route_completion is not None:
        status += f"   RC {route_completion:5.1f} %"
    status += f"   infractions {len(events)}"
    _text(bev, status, (4, bev.shape[0] - _text_box(status, s)[1] - 4), s)
    if not cameras:
        return bev
    return np.vstack([_camera_strip(cameras, layout.width, cam_h, s), bev])


class RouteRecorder:
    """Writes one route's video, one frame per :meth:`add` (every ``stride``-th).

    The writer opens lazily on the first frame (no file for a route that never ticked).

    Args:
        path: the video file (``.mp4``; becomes ``.avi`` if this OpenCV build cannot
            write MPEG-4, with a warning).
        fps: the rate of :meth:`add` calls, Hz (the tick rate); the video plays in real
            time at ``fps / stride``.
        town_map: the static map; None: ``get_town(state.town)`` at the first frame.
        route: the dense route (drawn thin), or None.
        size: (width, height) of the frame, px (:meth:`FrameLayout.sized`); overrides
            ``layout``'s size.
        layout, palette: the look of a frame.
        stride: record every ``stride``-th call (events are kept from every call).
        camera_ids: which ``input_data`` RGB sensors to show, in order (None: all).
        render_cameras: when ``input_data`` holds no RGB image (privileged agents),
            render the default InteractionNet cameras with a
            :class:`harness.sensors.SensorRig`; False shows the BEV alone.
        camera_period_s: render those cameras every this many simulation seconds
            (``sensor_tick``; in between the last image repeats). Three 320 x 160 renders
            cost about 0.13 s of CPU, so 0.1 s halves the cost of recording at 20 Hz.
        weather, daytime, seed: the look of rendered cameras (the route's).
    """

    def __init__(self, path: str | os.PathLike, fps: int = 20, town_map: Any = None,
                 route: DenseRoute | None = None, size: tuple[int, int] | None = None, *,
                 layout: FrameLayout = FIG5_LAYOUT, palette: BevPalette = PAPER_PALETTE,
                 stride: int = 1, camera_ids: Sequence[str] | None = None,
                 render_cameras: bool = True, camera_period_s: float = 0.1,
                 weather: str = "Clear", daytime: str = "Noon", seed: int = 0) -> None:
        if fps <= 0 or stride < 1:
            raise ValueError(f"RouteRecorder: need fps > 0 and stride >= 1, got {fps}, {stride}")
        if size is not None:
            layout = FrameLayout.sized(int(size[0]), int(size[1]), bev_range_m=layout.bev_range_m,
                                       banner_s=layout.banner_s, draw_route=layout.draw_route)
        self.path = Path(path)
        self.fps, self.stride, self.layout, self.palette = fps, stride, layout, palette
        self.town_map, self.route, self.camera_ids = town_map, route, camera_ids
        self.render_cameras, self.camera_period_s = render_cameras, camera_period_s
        self._look = (weather, daytime, seed)
        self.events: list[Event] = []
        self.frames_written = 0
        self.last_frame: np.ndarray | None = None  # the last frame written (for a PNG)
        self._calls = 0
        self._writer: cv2.VideoWriter | None = None
        self._tmp: Path | None = None
        self._static: StaticMap | None = None
        self._rig: Any = None
        self._closed = False

    # ---------------------------------------------------------------- writer

    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        size = (self.layout.width, self.layout.height)
        tried = []
        for fourcc, ext in CODECS:
            tmp = self.path.with_name(f".{self.path.stem}.partial{ext}")
            w = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*fourcc),
                                self.fps / self.stride, size)
            if w.isOpened():
                if tried:
                    warnings.warn(f"OpenCV cannot write {', '.join(tried)} here; recording "
                                  f"{fourcc} to {self.path.with_suffix(ext)} instead",
                                  RuntimeWarning, stacklevel=3)
                self._writer, self._tmp = w, tmp
                self.path = self.path.with_suffix(ext)
                return
            w.release()
            tmp.unlink(missing_ok=True)
            tried.append(f"{fourcc} {ext}")
        raise RuntimeError(f"cannot open a video writer for {self.path}: this OpenCV build "
                           f"writes none of {', '.join(tried)}; install opencv-python-headless "
                           "with FFmpeg")

    def _cameras(self, state: WorldState, input_data) -> list[tuple[str, np.ndarray]]:
        cams = camera_images(input_data, self.camera_ids)
        if cams or not self.render_cameras or self.layout.camera_height == 0:
            return cams
        if self._rig is None:
            from harness.sensors import SensorRig, SensorType, default_interactionnet_sensors

            w, h = self.layout.width // 3, self.layout.camera_height
            specs = [{**s, "sensor_tick": self.camera_period_s}
                     for s in default_interactionnet_sensors(w, h)
                     if s["type"] == SensorType.RGB.value]
            self._rig = SensorRig(specs, self._map(state), *self._look)
        return camera_images(self._rig.render(state))

    def _map(self, state: WorldState) -> Any:
        if self.town_map is None:
            from harness.world.towns import get_town

            self.town_map = get_town(state.town)
        return self.town_map

    # ---------------------------------------------------------------- public

    def add(self, state: WorldState, input_data: Mapping[str, Any] | None = None,
            predictions: Mapping[int, Any] | None = None, plan: np.ndarray | None = None,
            events: Sequence[Event] = (), route_completion: float | None = None) -> None:
        """Record a tick: the state after it, the agent's inputs (for the cameras), its
        predictions (``agent.predictions``), its (T, 2) world plan, and the tick's new
        events; ``route_completion`` (%) goes into the status line."""
        if self._closed:
            raise RuntimeError(f"RouteRecorder for {self.path} is closed")
        self.events.extend(events)
        self._calls += 1
        if (self._calls - 1) % self.stride:
            return
        if self._static is None:
            self._static = StaticMap(self._map(state))
        frame = compose_frame(state, self._static, cameras=self._cameras(state, input_data),
                              route=self.route, plan=plan, predictions=predictions,
                              events=self.events, route_completion=route_completion,
                              layout=self.layout, palette=self.palette)
        if self._writer is None:
            self._open()
        assert self._writer is not None
        self._writer.write(np.ascontiguousarray(frame))
        self.frames_written += 1
        self.last_frame = frame

    def close(self) -> Path | None:
        """Finalise the video and move it to :attr:`path`; returns it, or None when no
        frame was written (then no file exists). Safe to call twice and after errors."""
        self._closed = True
        if self._writer is None:
            return self.path if self.path.exists() and self.frames_written else None
        self._writer.release()
        self._writer = None
        assert self._tmp is not None
        if self.frames_written == 0:
            self._tmp.unlink(missing_ok=True)
            return None
        os.replace(self._tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Stop and remove the partial video (no file is left)."""
        self._closed = True
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
        self.frames_written = 0

    def __enter__(self) -> RouteRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
