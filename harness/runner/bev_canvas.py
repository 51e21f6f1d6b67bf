"""An ego-centred bird's-eye view drawn with OpenCV: the map, the actors and trajectories.

The BEV of the recorder (:mod:`harness.runner.recorder`) and of the paper's Fig. 5.
Frame: the ego is at the canvas centre and faces up; the ego's left is the canvas left.
For a world point ``p`` with ego position ``e`` and yaw ``psi``::

    forward = (p - e) . (cos psi, sin psi)       left = (p - e) . (-sin psi, cos psi)
    u = cx - left * ppm                          v = cy - forward * ppm

with ``(cx, cy) = (width / 2, height / 2)`` and ``ppm = height / range_m`` pixels per metre
(``u`` to the right, ``v`` down, pixel ``(i, j)`` centred on integer coordinates).
Colours are RGB in the palette and BGR in the returned image (OpenCV order).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from harness.world.layout import LightState, MarkingKind
from harness.world.state import ActorClass, WorldState

RGB = tuple[int, int, int]
SHIFT = 3
"""Sub-pixel bits of every OpenCV draw call (coordinates are multiplied by 2**SHIFT)."""
DASH_ON_M, DASH_OFF_M = 3.0, 3.0
"""Dash and gap length of dashed lane lines, m."""
STRIPE_M = 0.6
"""Width of one crosswalk stripe (and of the gap after it), m."""


@dataclass(frozen=True)
class BevPalette:
    """BEV colours, RGB 0-255. Fields name what is drawn in that colour."""

    background: RGB
    road: RGB
    lane_line: RGB
    unavailable: RGB
    sidewalk: RGB
    building: RGB
    crosswalk: RGB
    route: RGB
    ego: RGB
    vehicle: RGB
    bicycle: RGB
    parked: RGB
    pedestrian: RGB
    plan: RGB
    prediction: RGB
    light_red: RGB
    light_yellow: RGB
    light_green: RGB
    light_off: RGB
    stop_line: RGB
    event: RGB


PAPER_PALETTE = BevPalette(
    # Road, lane line, unavailable area, ego, other vehicles, planned and predicted
    # trajectories: the colours named in the captions of Figs. 4 and 5 of the paper
    # (shared/spec/interactionnet-paper.tex). The rest are ours.
    background=(226, 217, 226), road=(94, 70, 167), lane_line=(128, 30, 80),
    unavailable=(226, 217, 226), sidewalk=(196, 188, 200), building=(150, 143, 156),
    crosswalk=(150, 132, 205), route=(245, 245, 245), ego=(0, 255, 0),
    vehicle=(255, 255, 0), bicycle=(255, 200, 0), parked=(175, 170, 90),
    pedestrian=(255, 120, 0), plan=(255, 0, 0), prediction=(41, 174, 215),
    light_red=(235, 20, 20), light_yellow=(255, 215, 0), light_green=(20, 200, 60),
    light_off=(90, 90, 90), stop_line=(255, 255, 255), event=(255, 40, 40),
)
"""The paper's Fig. 5 colours."""


@dataclass(frozen=True)
class BevView:
    """The BEV canvas.

    Attributes:
        width, height: canvas size, px.
        range_m: metres from the bottom edge to the top edge (the ego sees
            ``range_m / 2`` ahead and behind); the horizontal extent follows the aspect.
    """

    width: int = 960
    height: int = 480
    range_m: float = 80.0

    def __post_init__(self) -> None:
        if self.width < 8 or self.height < 8 or not self.range_m > 0:
            raise ValueError(f"BevView: need width, height >= 8 px and range_m > 0, got {self}")

    @property
    def ppm(self) -> float:
        """Pixels per metre."""
        return self.height / self.range_m

    @property
    def centre(self) -> tuple[float, float]:
        """(u, v) of the ego, px."""
        return self.width / 2.0, self.height / 2.0

    @property
    def radius_m(self) -> float:
        """Distance from the ego to a canvas corner, m (anything farther is culled)."""
        return 0.5 * math.hypot(self.width, self.height) / self.ppm


def world_to_bev(xy: np.ndarray, ego_x: float, ego_y: float, ego_yaw: float,
                 view: BevView) -> np.ndarray:
    """World points (..., 2) m -> canvas (u, v) (..., 2) px, float (module docstring)."""
    d = np.asarray(xy, dtype=np.float64) - (ego_x, ego_y)
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    fwd = d[..., 0] * c + d[..., 1] * s
    left = -d[..., 0] * s + d[..., 1] * c
    cx, cy = view.centre
    return np.stack([cx - left * view.ppm, cy - fwd * view.ppm], axis=-1)


def trajectory_xy(value: Any) -> np.ndarray | None:
    """(T, 2) world positions from a prediction: an array (T, 2), or a ``(times, xy)``
    or ``(xy, times)`` pair (the agent API publishes ``(times, xy)``); None if neither."""
    try:
        if isinstance(value, tuple | list) and len(value) == 2:
            parts = [np.asarray(v, np.float64) for v in value]
            if parts[0].ndim != parts[1].ndim:
                value = parts[0] if parts[0].ndim == 2 else parts[1]
        xy = np.asarray(value, np.float64)
    except (TypeError, ValueError):
        return None
    return xy if xy.ndim == 2 and xy.shape[1] == 2 else None


def box_corners(x, y, yaw, length, width, front: float = 0.0) -> np.ndarray:
    """Corners (N, 4, 2) of oriented boxes; ``front`` > 0 keeps only that fraction of
    the box length at its front (the heading marker)."""
    x, y, yaw, length, width = (np.atleast_1d(np.asarray(a, np.float64))
                                for a in (x, y, yaw, length, width))
    back = 0.5 * length - front * length if front > 0 else -0.5 * length
    fx = np.stack([0.5 * length, 0.5 * length, back, back], -1)
    fy = np.stack([0.5 * width, -0.5 * width, -0.5 * width, 0.5 * width], -1)
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    return np.stack([x[:, None] + fx * c - fy * s, y[:, None] + fx * s + fy * c], -1)


def _bgr(rgb: RGB) -> tuple[int, int, int]:
    return int(rgb[2]), int(rgb[1]), int(rgb[0])


def _fix(uv: np.ndarray) -> np.ndarray:
    return np.round(uv * (1 << SHIFT)).astype(np.int32)


def _dashes(points: np.ndarray) -> list[np.ndarray]:
    """Cut a polyline (M, 2) into dashes of DASH_ON_M separated by DASH_OFF_M."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    out = []
    for a in np.arange(0.0, s[-1], DASH_ON_M + DASH_OFF_M):
        b = min(a + DASH_ON_M, s[-1])
        inner = points[(s > a) & (s < b)]
        ends = [np.interp(a, s, points[:, k]) for k in (0, 1)], [np.interp(b, s, points[:, k])
                                                                  for k in (0, 1)]
        out.append(np.vstack([ends[0], inner, ends[1]]))
    return out


def _stripes(poly: np.ndarray) -> list[np.ndarray]:
    """Zebra stripes of a 4-corner crosswalk: bars across its short side."""
    if len(poly) != 4:
        return [poly]
    p0, p1, _, p3 = poly
    a, b = p1 - p0, p3 - p0  # two edges from p0
    if np.linalg.norm(a) < np.linalg.norm(b):
        a, b = b, a  # a: the long edge (the stripes are laid along it)
    n = np.linalg.norm(a)
    u = a / max(n, 1e-9)
    return [np.array([p0 + u * t, p0 + u * min(t + STRIPE_M, n),
                      p0 + u * min(t + STRIPE_M, n) + b, p0 + u * t + b])
            for t in np.arange(0.0, n, 2 * STRIPE_M)]


class _Shapes:
    """Polygons or polylines with their bounding boxes, for culling."""

    def __init__(self, shapes: Iterable[np.ndarray]):
        self.items = [np.asarray(p, np.float64)[:, :2] for p in shapes if len(p) >= 2]
        self.boxes = (np.array([[p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()]
                                for p in self.items]) if self.items else np.zeros((0, 4)))


    def near(self, x: float, y: float, r: float, tf) -> list[np.ndarray]:
        """The shapes whose bounding box comes within ``r`` m of (x, y), mapped through
        ``tf`` ((K, 2) world m -> (K, 2) int px) in one call."""
        idx = np.flatnonzero((self.boxes[:, 0] <= x + r) & (self.boxes[:, 2] >= x - r)
                             & (self.boxes[:, 1] <= y + r) & (self.boxes[:, 3] >= y - r))
        if idx.size == 0:
            return []
        sel = [self.items[i] for i in idx]
        return np.split(tf(np.concatenate(sel)), np.cumsum([len(p) for p in sel])[:-1])


class StaticMap:
    """A town's drawable geometry, prepared once (cull boxes, dashes, zebra stripes).

    Args:
        town_map: anything with ``.layers`` (:class:`~harness.world.layout.MapLayers`),
            ``.traffic_lights`` and ``.stop_signs``.
    """

    def __init__(self, town_map) -> None:
        lay = town_map.layers
        self.name = getattr(town_map, "name", "")
        self.unavailable = _Shapes(a.polygon for a in lay.unavailable)
        self.sidewalks = _Shapes(a.polygon for a in lay.sidewalks)
        self.buildings = _Shapes(a.polygon for a in lay.buildings)
        self.road = _Shapes(a.polygon for a in lay.road)
        self.crosswalks = _Shapes(s for c in lay.crosswalks for s in _stripes(c.polygon))
        lines: list[np.ndarray] = []
        double: list[np.ndarray] = []
        for mk in lay.markings:
            pts = np.asarray(mk.points, np.float64)
            if mk.kind is MarkingKind.DASHED:
                lines.extend(_dashes(pts))
            elif mk.kind is MarkingKind.DOUBLE_SOLID:
                double.append(pts)
            else:
                lines.append(pts)
        self.lines, self.double_lines = _Shapes(lines), _Shapes(double)
        self.lights = [(tl.id, np.array([sl.start, sl.end], np.float64))
                       for tl in town_map.traffic_lights for sl in tl.stop_lines]
        self.stop_lines = _Shapes(np.array([sl.start, sl.end], np.float64)
                                  for ss in town_map.stop_signs for sl in ss.stop_lines)


@dataclass(frozen=True)
class Marker:
    """A ring drawn at a world ``location`` (x, y) m, e.g. where an infraction happened."""

    location: tuple[float, float]
    radius_m: float = 2.5


class BevPainter:
    """Draws one BEV image per call to :meth:`draw`.

    Args:
        static: the town geometry. view: the canvas. palette: the colours.
    """

    def __init__(self, static: StaticMap, view: BevView = BevView(),
                 palette: BevPalette = PAPER_PALETTE) -> None:
        self.static, self.view, self.palette = static, view, palette
        self._px = lambda m: max(1, int(round(m * view.ppm)))

    def draw(self, state: WorldState, *, route_xy: np.ndarray | None = None,
             plan: np.ndarray | None = None,
             predictions: Mapping[int, np.ndarray] | None = None,
             markers: Sequence[Marker] = ()) -> np.ndarray:
        """The BEV of ``state``: (height, width, 3) uint8 BGR.

        Args:
            state: the world snapshot (ego, actors, light states).
            route_xy: (M, 2) world route points, m, drawn as a thin line.
            plan: (T, 2) the ego's planned world positions, m.
            predictions: actor id -> (T, 2) predicted world positions, m.
            markers: rings at event locations.
        """
        v, pal, e = self.view, self.palette, state.ego
        img = np.empty((v.height, v.width, 3), np.uint8)
        img[:] = _bgr(pal.background)
        tf = lambda xy: _fix(world_to_bev(xy, e.x, e.y, e.yaw, v))  # noqa: E731
        r = v.radius_m + 5.0
        st = self.static
        for shapes, colour in ((st.unavailable, pal.unavailable), (st.sidewalks, pal.sidewalk),
                               (st.road, pal.road), (st.crosswalks, pal.crosswalk),
                               (st.buildings, pal.building)):
            polys = shapes.near(e.x, e.y, r, tf)
            if polys:
                cv2.fillPoly(img, polys, _bgr(colour), cv2.LINE_8, SHIFT)
        for shapes, width in ((st.lines, 0.15), (st.double_lines, 0.35)):
            lines = shapes.near(e.x, e.y, r, tf)
            if lines:
                cv2.polylines(img, lines, False, _bgr(pal.lane_line), self._px(width),
                              cv2.LINE_AA, SHIFT)
        self._signals(img, state, tf, r)
        if route_xy is not None and len(route_xy) >= 2:
            cv2.polylines(img, [tf(route_xy)], False, _bgr(pal.route), 1, cv2.LINE_AA, SHIFT)
        self._actors(img, state, tf)
        for pid, xy in (predictions or {}).items():
            start = self._actor_xy(state, pid)
            self._trajectory(img, tf, xy, start, pal.prediction)
        if plan is not None:
            self._trajectory(img, tf, plan, (e.x, e.y), pal.plan)
        for m in markers:
            c = tuple(int(q) for q in tf(np.asarray(m.location[:2])))
            cv2.circle(img, c, self._px(m.radius_m) << SHIFT, _bgr(pal.event), 2,
                       cv2.LINE_AA, SHIFT)
        return img

    def _signals(self, img: np.ndarray, state: WorldState, tf, r: float) -> None:
        pal, e = self.palette, state.ego
        colour = {LightState.RED: pal.light_red, LightState.YELLOW: pal.light_yellow,
                  LightState.GREEN: pal.light_green, LightState.OFF: pal.light_off}
        th = self._px(0.6)
        for lid, seg in self.static.lights:
            if abs(seg[0, 0] - e.x) > r or abs(seg[0, 1] - e.y) > r:
                continue
            st = state.lights.get(lid, LightState.OFF)
            cv2.polylines(img, [tf(seg)], False, _bgr(colour[LightState(st)]), th,
                          cv2.LINE_AA, SHIFT)
        stops = self.static.stop_lines.near(e.x, e.y, r, tf)
        if stops:
            cv2.polylines(img, stops, False, _bgr(pal.stop_line), th, cv2.LINE_AA, SHIFT)

    def _actors(self, img: np.ndarray, state: WorldState, tf) -> None:
        pal, a, e = self.palette, state.actors, state.ego
        near = (np.abs(a.x - e.x) < self.view.radius_m + 5) & \
            (np.abs(a.y - e.y) < self.view.radius_m + 5)
        for cls, colour in ((ActorClass.PARKED, pal.parked), (ActorClass.VEHICLE, pal.vehicle),
                            (ActorClass.BICYCLE, pal.bicycle)):
            k = near & (a.cls == int(cls))
            if k.any():
                self._boxes(img, tf, a.x[k], a.y[k], a.yaw[k], a.length[k], a.width[k], colour)
        k = near & (a.cls == int(ActorClass.PEDESTRIAN))
        rad = max(2, int(round(0.45 * self.view.ppm)))
        for uv in tf(np.stack([a.x[k], a.y[k]], -1)):
            cv2.circle(img, (int(uv[0]), int(uv[1])), rad << SHIFT, _bgr(pal.pedestrian), -1,
                       cv2.LINE_AA, SHIFT)
        self._boxes(img, tf, e.x, e.y, e.yaw, e.length, e.width, pal.ego)

    def _boxes(self, img, tf, x, y, yaw, length, width, colour: RGB) -> None:
        """Filled boxes with a darker front quarter (the heading)."""
        body = list(tf(box_corners(x, y, yaw, length, width)))
        front = list(tf(box_corners(x, y, yaw, length, width, front=0.25)))
        cv2.fillPoly(img, body, _bgr(colour), cv2.LINE_AA, SHIFT)
        dark = tuple(int(q * 0.55) for q in colour)
        cv2.fillPoly(img, front, _bgr(dark), cv2.LINE_AA, SHIFT)  # type: ignore[arg-type]
        cv2.polylines(img, body, True, (20, 20, 20), 1, cv2.LINE_AA, SHIFT)

    @staticmethod
    def _actor_xy(state: WorldState, actor_id: int) -> tuple[float, float] | None:
        hit = np.flatnonzero(state.actors.id == actor_id)
        if hit.size == 0:
            return None
        i = int(hit[0])
        return float(state.actors.x[i]), float(state.actors.y[i])

    def _trajectory(self, img, tf, xy: np.ndarray, start, colour: RGB) -> None:
        pts = np.asarray(xy, np.float64).reshape(-1, 2)
        if pts.size == 0 or not np.isfinite(pts).all():
            return
        line = pts if start is None else np.vstack([start, pts])
        uv = tf(line)
        cv2.polylines(img, [uv], False, _bgr(colour), 2, cv2.LINE_AA, SHIFT)
        rad = max(2, int(round(0.35 * self.view.ppm)))
        for p in uv[0 if start is None else 1:]:
            cv2.circle(img, (int(p[0]), int(p[1])), rad << SHIFT, _bgr(colour), -1,
                       cv2.LINE_AA, SHIFT)
