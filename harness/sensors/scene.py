"""WorldState + static map -> the 3-D primitives the renderers draw.

* **ground**: the material raster (:mod:`harness.sensors.ground`), plane z = 0.
* **boxes**: oriented 3-D boxes: vehicles, parked cars and pedestrians with
  their real extents, traffic-light poles and heads, stop-sign poles.
* **walls**: vertical rectangles on a 2-D segment: building walls (seen by
  cameras and the LiDAR) and curbs (LiDAR only; cameras see curbs as a ground
  band, which is the same thing at 15 cm).
* **panels**: flat convex polygons for cameras only: the lit lamp of each
  traffic light in its current colour, and the stop-sign plates.

:class:`TownScene` holds what never changes (built once per town object and
cached); :func:`build_scene` adds the actors of one WorldState. The ego itself
is not drawn (its sensors would see its roof; CARLA agents filter it anyway).
"""

from __future__ import annotations

import enum
import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.path import Path

from harness.sensors.ground import GroundMap, GroundWindow
from harness.sensors.semantic import SemanticClass as S
from harness.world.layout import LightState
from harness.world.state import ActorClass, EgoState, WorldState

CULL_RADIUS_M = 130.0
"""Primitives farther than this from the ego are not drawn."""
DEFAULT_BUILDING_HEIGHT_M, DEFAULT_CURB_HEIGHT_M = 6.0, 0.15

VEHICLE_BGR = np.array([
    (0.90, 0.90, 0.90), (0.12, 0.12, 0.13), (0.68, 0.68, 0.70), (0.12, 0.12, 0.72),
    (0.70, 0.32, 0.10), (0.40, 0.16, 0.06), (0.20, 0.48, 0.16), (0.10, 0.72, 0.85),
    (0.10, 0.42, 0.88), (0.44, 0.44, 0.46), (0.16, 0.10, 0.45), (0.55, 0.50, 0.10),
], np.float32)
"""Car paint colours (BGR); an actor's colour is picked by a hash of its id."""
CLOTHES_BGR = np.array([
    (0.55, 0.25, 0.10), (0.15, 0.15, 0.60), (0.20, 0.55, 0.25), (0.60, 0.60, 0.60),
    (0.15, 0.15, 0.15), (0.20, 0.55, 0.80), (0.55, 0.20, 0.55),
], np.float32)
FACADE_BGR = np.array([
    (0.55, 0.60, 0.68), (0.42, 0.45, 0.52), (0.60, 0.58, 0.55), (0.35, 0.38, 0.48),
    (0.48, 0.52, 0.62),
], np.float32)
LAMP_BGR = {LightState.RED: (0.15, 0.15, 1.0), LightState.YELLOW: (0.05, 0.80, 1.0),
            LightState.GREEN: (0.45, 1.0, 0.25), LightState.OFF: (0.10, 0.10, 0.10)}
LAMP_Z = {LightState.RED: 0.33, LightState.YELLOW: 0.0, LightState.GREEN: -0.33,
          LightState.OFF: 0.0}
"""Lamp colour (BGR) and its height on the head, m, per light state."""
REFLECTIVITY = {"vehicle": 0.6, "pedestrian": 0.35, "pole": 0.5, "building": 0.4, "curb": 0.4}
"""LiDAR reflectivity of solid objects (our choice; ground materials: ground.MATERIALS)."""


class BoxKind(enum.IntEnum):
    VEHICLE = 0
    PEDESTRIAN = 1
    POLE = 2
    LIGHT_HEAD = 3


@dataclass(frozen=True)
class Boxes:
    """(B,) arrays of oriented boxes, world frame: centre ``cx, cy``, ``yaw`` rad,
    ``length`` along yaw, ``width``, bottom ``z0`` and top ``z1`` m; ``sem`` uint8
    class, ``bgr`` (B, 3) albedo, ``reflect`` LiDAR reflectivity, ``kind`` BoxKind,
    ``ident`` actor id (or light / sign id)."""

    cx: np.ndarray
    cy: np.ndarray
    yaw: np.ndarray
    length: np.ndarray
    width: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    sem: np.ndarray
    bgr: np.ndarray
    reflect: np.ndarray
    kind: np.ndarray
    ident: np.ndarray

    def __len__(self) -> int:
        return int(self.cx.shape[0])

    def take(self, idx: np.ndarray) -> Boxes:
        return Boxes(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))

    @staticmethod
    def concat(parts: list[Boxes]) -> Boxes:
        return Boxes(*(np.concatenate([getattr(p, f) for p in parts])
                       for f in Boxes.__dataclass_fields__))


@dataclass(frozen=True)
class Walls:
    """(S,) vertical rectangles over segments ``(x0, y0) -> (x1, y1)`` from ``z0``
    to ``z1``; the outward side is to the right of the segment direction.
    ``camera`` (S,) bool: drawn by cameras (buildings) or LiDAR only (curbs)."""

    x0: np.ndarray
    y0: np.ndarray
    x1: np.ndarray
    y1: np.ndarray
    z0: np.ndarray
    z1: np.ndarray
    sem: np.ndarray
    bgr: np.ndarray
    reflect: np.ndarray
    camera: np.ndarray

    def take(self, idx: np.ndarray) -> Walls:
        return Walls(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))


@dataclass(frozen=True)
class Panels:
    """Camera-only flat convex polygons: ``verts`` list of (K, 3) world arrays,
    facing ``normal`` (P, 3) (one-sided), ``sem`` (P,), ``bgr`` (P, 3),
    ``emissive`` (P,) bool (lit lamps keep their colour at night)."""

    verts: list[np.ndarray]
    normal: np.ndarray
    sem: np.ndarray
    bgr: np.ndarray
    emissive: np.ndarray


@dataclass(frozen=True)
class Scene:
    """Everything the renderers need for one WorldState."""

    ego: EgoState
    ground: GroundWindow
    boxes: Boxes
    walls: Walls
    panels: Panels


def _boxes(n: int, **kw: Any) -> Boxes:
    f = np.zeros(n)
    base = dict(cx=f, cy=f, yaw=f, length=f, width=f, z0=f, z1=f,
                sem=np.zeros(n, np.uint8), bgr=np.zeros((n, 3), np.float32),
                reflect=np.zeros(n, np.float32), kind=np.zeros(n, np.uint8),
                ident=np.zeros(n, np.int64))
    base.update({k: np.asarray(v, base[k].dtype) for k, v in kw.items()})
    return Boxes(**base)


def id_hash(ids: np.ndarray) -> np.ndarray:
    """Deterministic 32-bit hash of integer ids (Knuth multiplicative)."""
    return (np.asarray(ids, np.int64) * 2654435761) & 0xFFFFFFFF


def _signed_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _ring_edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Edges of a polygon oriented counter-clockwise (so outward is to the right)."""
    p = np.asarray(poly, float)
    if len(p) > 1 and np.allclose(p[0], p[-1]):
        p = p[:-1]
    if _signed_area(p) < 0:
        p = p[::-1]
    return p, np.roll(p, -1, axis=0)


class TownScene:
    """Static primitives and the ground raster of one town (``town_map`` is any
    object with ``.layers``, ``.traffic_lights`` and ``.stop_signs``)."""

    def __init__(self, town_map: Any, ground_res: float = 0.1) -> None:
        layers = town_map.layers
        self.ground = GroundMap(layers, res=ground_res)
        self.walls = self._walls(layers)
        self.lights = tuple(town_map.traffic_lights)
        self.stop_signs = tuple(town_map.stop_signs)
        self.static_boxes = self._signal_boxes()

    @staticmethod
    def _walls(layers: Any) -> Walls:
        segs, meta = [], []
        for k, area in enumerate(layers.buildings):
            a, b = _ring_edges(area.polygon)
            h = area.height if area.height > 0 else DEFAULT_BUILDING_HEIGHT_M
            segs.append(np.hstack([a, b]))
            meta += [(h, S.BUILDING, FACADE_BGR[k % len(FACADE_BGR)], REFLECTIVITY["building"],
                      True)] * len(a)
        roads = [Path(np.asarray(r.polygon, float)) for r in layers.road]
        for area in layers.sidewalks:
            a, b = _ring_edges(area.polygon)
            d = b - a
            length = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
            n = np.stack([d[:, 1], -d[:, 0]], 1) / length[:, None]
            probe = (a + b) / 2 + 0.3 * n
            on_road = np.zeros(len(a), bool)
            for r in roads:
                on_road |= r.contains_points(probe)
            h = area.height if area.height > 0 else DEFAULT_CURB_HEIGHT_M
            segs.append(np.hstack([a, b])[on_road])
            curb = (h, S.SIDEWALK, (0.7, 0.7, 0.7), REFLECTIVITY["curb"], False)
            meta += [curb] * int(on_road.sum())
        seg = np.vstack(segs) if segs else np.zeros((0, 4))
        n = len(seg)
        cols = list(zip(*meta)) if meta else [(), (), (), (), ()]
        return Walls(seg[:, 0], seg[:, 1], seg[:, 2], seg[:, 3], np.zeros(n),
                     np.array(cols[0], float), np.array(cols[1], np.uint8),
                     np.array(cols[2], np.float32).reshape(n, 3), np.array(cols[3], np.float32),
                     np.array(cols[4], bool))

    def _signal_boxes(self) -> Boxes:
        rows = []  # cx, cy, yaw, length, width, z0, z1, sem, bgr, reflect, kind, ident
        for tl in self.lights:
            x, y, z = tl.position
            rows.append((x, y, tl.yaw, 0.30, 0.42, z - 0.55, z + 0.55, S.TRAFFIC_LIGHT,
                         (0.12, 0.14, 0.14), REFLECTIVITY["pole"], BoxKind.LIGHT_HEAD, tl.id))
            rows.append((x, y, tl.yaw, 0.18, 0.18, 0.0, z - 0.55, S.POLE, (0.35, 0.36, 0.36),
                         REFLECTIVITY["pole"], BoxKind.POLE, tl.id))
        for ss in self.stop_signs:
            x, y, z = ss.position
            top = max(z, 1.2) - 0.4
            rows.append((x, y, ss.yaw, 0.08, 0.08, 0.0, top, S.POLE, (0.55, 0.56, 0.56),
                         REFLECTIVITY["pole"], BoxKind.POLE, ss.id))
        if not rows:
            return _boxes(0)
        cols = list(zip(*rows))
        names = list(Boxes.__dataclass_fields__)
        return _boxes(len(rows), **{n: np.array(c) for n, c in zip(names, cols)})

    def panels(self, lights: dict[int, LightState], ex: float, ey: float) -> Panels:
        """Lamp panels in the current light states plus stop-sign plates near (ex, ey)."""
        verts, normal, sem, bgr, emissive = [], [], [], [], []
        for tl in self.lights:
            x, y, z = tl.position
            if math.hypot(x - ex, y - ey) > CULL_RADIUS_M:
                continue
            st = lights.get(tl.id, LightState.OFF)
            f = np.array([math.cos(tl.yaw), math.sin(tl.yaw), 0.0])
            c = np.array([x, y, z + LAMP_Z[st]]) + 0.16 * f
            verts.append(_square(c, f, 0.13))
            normal.append(f)
            sem.append(S.TRAFFIC_LIGHT)
            bgr.append(LAMP_BGR[st])
            emissive.append(st is not LightState.OFF)
        for ss in self.stop_signs:
            x, y, z = ss.position
            if math.hypot(x - ex, y - ey) > CULL_RADIUS_M:
                continue
            f = np.array([math.cos(ss.yaw), math.sin(ss.yaw), 0.0])
            c = np.array([x, y, max(z, 1.2)])
            for side, colour in ((1.0, (0.10, 0.08, 0.75)), (-1.0, (0.55, 0.55, 0.55))):
                verts.append(_octagon(c + side * 0.06 * f, side * f, 0.38))
                normal.append(side * f)
                sem.append(S.TRAFFIC_SIGN)
                bgr.append(colour)
                emissive.append(False)
        return Panels(verts, np.array(normal, float).reshape(-1, 3), np.array(sem, np.uint8),
                      np.array(bgr, np.float32).reshape(-1, 3), np.array(emissive, bool))


def _square(c: np.ndarray, f: np.ndarray, h: float) -> np.ndarray:
    r = np.array([-f[1], f[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    return np.array([c - h * r - h * up, c + h * r - h * up, c + h * r + h * up,
                     c - h * r + h * up])


def _octagon(c: np.ndarray, f: np.ndarray, radius: float) -> np.ndarray:
    r = np.array([-f[1], f[0], 0.0])
    a = np.pi / 8 + np.arange(8) * np.pi / 4
    return c + radius * (np.cos(a)[:, None] * r + np.sin(a)[:, None] * np.array([0.0, 0.0, 1.0]))


_TOWN_CACHE: weakref.WeakKeyDictionary[Any, TownScene] = weakref.WeakKeyDictionary()


def town_scene(town_map: Any) -> TownScene:
    """The cached :class:`TownScene` of a town object (built on first use)."""
    try:
        ts = _TOWN_CACHE.get(town_map)
    except TypeError:  # not weak-referenceable / hashable: no caching
        return TownScene(town_map)
    if ts is None:
        ts = TownScene(town_map)
        _TOWN_CACHE[town_map] = ts
    return ts


def actor_boxes(state: WorldState) -> Boxes:
    """Boxes of every actor of the state (vehicles, parked cars, cyclists, pedestrians)."""
    a = state.actors
    n = len(a)
    if n == 0:
        return _boxes(0)
    ped = a.cls == ActorClass.PEDESTRIAN
    h = id_hash(a.id)
    bgr = VEHICLE_BGR[h % len(VEHICLE_BGR)] * (0.9 + ((h >> 8) % 16)[:, None] / 75.0)
    bgr[ped] = CLOTHES_BGR[h[ped] % len(CLOTHES_BGR)]
    return _boxes(
        n, cx=a.x, cy=a.y, yaw=a.yaw, length=a.length, width=a.width,
        z0=a.z - a.height / 2, z1=a.z + a.height / 2,
        sem=np.where(ped, S.PEDESTRIAN, S.VEHICLE), bgr=np.clip(bgr, 0, 1),
        reflect=np.where(ped, REFLECTIVITY["pedestrian"], REFLECTIVITY["vehicle"]),
        kind=np.where(ped, BoxKind.PEDESTRIAN, BoxKind.VEHICLE), ident=a.id,
    )


def build_scene(state: WorldState, town: TownScene) -> Scene:
    """All primitives within :data:`CULL_RADIUS_M` of the ego."""
    ex, ey = state.ego.x, state.ego.y
    boxes = Boxes.concat([actor_boxes(state), town.static_boxes])
    near = np.hypot(boxes.cx - ex, boxes.cy - ey) < CULL_RADIUS_M
    w = town.walls
    # distance from the ego to each segment
    dx, dy = w.x1 - w.x0, w.y1 - w.y0
    t = np.clip(((ex - w.x0) * dx + (ey - w.y0) * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0, 1)
    wnear = np.hypot(w.x0 + t * dx - ex, w.y0 + t * dy - ey) < CULL_RADIUS_M
    return Scene(
        ego=state.ego,
        ground=town.ground.window(ex, ey),
        boxes=boxes.take(np.flatnonzero(near)),
        walls=w.take(np.flatnonzero(wnear)),
        panels=town.panels(state.lights, ex, ey),
    )
