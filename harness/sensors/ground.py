"""The ground of a town as a material raster (roads, paint, sidewalks, verge).

Cameras, the LiDAR and the BEV ground truth all read the ground from the same
raster, so their classes agree. The raster is built per *window* (a square of
``2 * half_size`` m around a centre snapped to a ``snap`` m grid), so its
content is a pure function of the town and the ego position (deterministic),
memory stays bounded and a window is re-drawn only when the ego has moved
about ``snap`` m. :class:`GroundMap` caches the last two windows.
"""

from __future__ import annotations

import enum
import math
from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np

from harness.sensors.semantic import SemanticClass
from harness.world.layout import MapLayers, MarkingKind

DASH_M, GAP_M = 3.0, 6.0
"""Dashed lane line: 3 m paint, 6 m gap."""
LINE_WIDTH_M, STOP_LINE_WIDTH_M = 0.15, 0.40
STRIPE_M = 0.5
"""Crosswalk stripe width and gap, m."""


class Material(enum.IntEnum):
    """Ground materials of the raster (uint8)."""

    NONE = 0  # outside every polygon: verge
    TERRAIN = 1  # the unavailable area
    ROAD = 2
    SIDEWALK = 3
    CURB = 4
    LANE_WHITE = 5
    LANE_YELLOW = 6
    CROSSWALK = 7
    STOP_LINE = 8
    BUILDING = 9


@dataclass(frozen=True)
class MaterialInfo:
    """One row of :data:`MATERIALS`: semantic class, BGR albedo in [0, 1],
    LiDAR reflectivity in [0, 1], and whether rain darkens it."""

    material: Material
    semantic: SemanticClass
    bgr: tuple[float, float, float]
    reflectivity: float
    wets: bool


MATERIALS: tuple[MaterialInfo, ...] = (
    MaterialInfo(Material.NONE, SemanticClass.TERRAIN, (0.30, 0.45, 0.40), 0.20, False),
    MaterialInfo(Material.TERRAIN, SemanticClass.TERRAIN, (0.28, 0.50, 0.42), 0.20, False),
    MaterialInfo(Material.ROAD, SemanticClass.ROAD, (0.33, 0.32, 0.32), 0.12, True),
    MaterialInfo(Material.SIDEWALK, SemanticClass.SIDEWALK, (0.58, 0.60, 0.62), 0.35, True),
    MaterialInfo(Material.CURB, SemanticClass.SIDEWALK, (0.75, 0.76, 0.78), 0.40, True),
    MaterialInfo(Material.LANE_WHITE, SemanticClass.ROAD_LINE, (0.88, 0.88, 0.88), 0.80, True),
    MaterialInfo(Material.LANE_YELLOW, SemanticClass.ROAD_LINE, (0.15, 0.72, 0.88), 0.75, True),
    MaterialInfo(Material.CROSSWALK, SemanticClass.ROAD_LINE, (0.85, 0.85, 0.85), 0.80, True),
    MaterialInfo(Material.STOP_LINE, SemanticClass.ROAD_LINE, (0.90, 0.90, 0.90), 0.80, True),
    MaterialInfo(Material.BUILDING, SemanticClass.BUILDING, (0.45, 0.45, 0.48), 0.40, False),
)
"""Material table: LiDAR intensity = reflectivity * exp(-attenuation * distance).
Reflectivities are our choice (paint is retro-reflective, asphalt dark)."""

MATERIAL_SEMANTIC = np.array([m.semantic for m in MATERIALS], np.uint8)
MATERIAL_BGR = np.array([m.bgr for m in MATERIALS], np.float32)
MATERIAL_REFLECTIVITY = np.array([m.reflectivity for m in MATERIALS], np.float32)
MATERIAL_WETS = np.array([m.wets for m in MATERIALS], bool)
ROAD_MATERIALS = (Material.ROAD, Material.LANE_WHITE, Material.LANE_YELLOW,
                  Material.CROSSWALK, Material.STOP_LINE)
PAINT_MATERIALS = (Material.LANE_WHITE, Material.LANE_YELLOW, Material.CROSSWALK,
                   Material.STOP_LINE)


@dataclass(frozen=True)
class GroundWindow:
    """A material raster: ``raster[i, j]`` covers world x in
    ``[x0 + j res, x0 + (j + 1) res)`` and y in ``[y0 + i res, y0 + (i + 1) res)``."""

    raster: np.ndarray
    x0: float
    y0: float
    res: float

    def lookup(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Materials (uint8, shape of ``x``) at world points; NONE outside the window."""
        j = np.floor((x - self.x0) * (1.0 / self.res)).astype(np.int32)
        i = np.floor((y - self.y0) * (1.0 / self.res)).astype(np.int32)
        h, w = self.raster.shape
        inside = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        return np.where(inside, self.raster[i.clip(0, h - 1), j.clip(0, w - 1)],
                        np.uint8(Material.NONE)).astype(np.uint8)

    def lookup_cells(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Materials and integer world cell ids (int64, for world-anchored textures)."""
        fj = np.floor((x - self.x0) * (1.0 / self.res))
        fi = np.floor((y - self.y0) * (1.0 / self.res))
        h, w = self.raster.shape
        inside = (fi >= 0) & (fi < h) & (fj >= 0) & (fj < w)
        i = np.where(inside, fi, 0).astype(np.int32)
        j = np.where(inside, fj, 0).astype(np.int32)
        out = np.where(inside, self.raster[i, j], np.uint8(Material.NONE)).astype(np.uint8)
        cell = (fi.astype(np.int64) + int(round(self.y0 / self.res))) * 1_000_003 + (
            fj.astype(np.int64) + int(round(self.x0 / self.res)))
        return out, cell


def _resample(points: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Polyline (M, 2) -> points every ``step`` m and their arc length."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        return points[:1], s[:1]
    q = np.append(np.arange(0.0, s[-1], step), s[-1])
    return np.stack([np.interp(q, s, points[:, 0]), np.interp(q, s, points[:, 1])], 1), q


def dash_pieces(points: np.ndarray, dash: float = DASH_M, gap: float = GAP_M) -> list[np.ndarray]:
    """Split a polyline into its painted dashes (list of (K, 2) polylines)."""
    pts, s = _resample(np.asarray(points, float), 0.25)
    on = (s % (dash + gap)) < dash
    pieces, start = [], None
    for k, flag in enumerate(np.append(on, False)):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            if k - start >= 2:
                pieces.append(pts[start:k])
            start = None
    return pieces


def offset_polyline(points: np.ndarray, d: float) -> np.ndarray:
    """Polyline shifted ``d`` m to its left (CCW normal)."""
    p = np.asarray(points, float)
    t = np.gradient(p, axis=0)
    t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-9)
    return p + d * np.stack([-t[:, 1], t[:, 0]], axis=1)


def crosswalk_stripes(polygon: np.ndarray) -> list[np.ndarray]:
    """Zebra stripes of a 4-corner crosswalk: bars across its short side,
    ``STRIPE_M`` wide with equal gaps along its long side."""
    p = np.asarray(polygon, float)[:4]
    e1, e2 = p[1] - p[0], p[3] - p[0]
    if np.linalg.norm(e1) < np.linalg.norm(e2):
        e1, e2 = e2, e1
    long_len = float(np.linalg.norm(e1))
    u = e1 / max(long_len, 1e-9)
    n = max(1, int(long_len // (2 * STRIPE_M)))
    margin = (long_len - (2 * n - 1) * STRIPE_M) / 2.0
    out = []
    for k in range(n):
        a = p[0] + u * (margin + 2 * k * STRIPE_M)
        b = a + u * STRIPE_M
        out.append(np.array([a, b, b + e2, a + e2]))
    return out


class GroundMap:
    """Windowed material rasters of one town (built lazily, two cached)."""

    def __init__(self, layers: MapLayers, res: float = 0.1, half_size: float = 128.0,
                 snap: float = 32.0) -> None:
        self.res, self.half_size, self.snap = res, half_size, snap
        self._windows: OrderedDict[tuple[int, int], GroundWindow] = OrderedDict()
        white, yellow = [], []
        for m in layers.markings:
            pts = np.asarray(m.points, float)
            if m.kind is MarkingKind.DOUBLE_SOLID:
                lines = [offset_polyline(pts, 0.12), offset_polyline(pts, -0.12)]
            elif m.kind is MarkingKind.DASHED:
                lines = dash_pieces(pts)
            else:
                lines = [pts]
            (yellow if m.yellow else white).extend(lines)

        def polys(areas) -> list[np.ndarray]:
            return [np.asarray(a.polygon, float) for a in areas]

        # Drawing order: later layers paint over earlier ones.
        # (material, polygons or polylines, line width m (0 = filled), closed)
        self._layers: list[tuple[Material, list[np.ndarray], float, bool]] = [
            (Material.TERRAIN, polys(layers.unavailable), 0.0, False),
            (Material.ROAD, polys(layers.road), 0.0, False),
            (Material.SIDEWALK, polys(layers.sidewalks), 0.0, False),
            (Material.CURB, polys(layers.sidewalks), 0.2, True),
            (Material.BUILDING, polys(layers.buildings), 0.0, False),
            (Material.LANE_WHITE, white, LINE_WIDTH_M, False),
            (Material.LANE_YELLOW, yellow, LINE_WIDTH_M, False),
            (Material.CROSSWALK,
             [s for c in layers.crosswalks for s in crosswalk_stripes(c.polygon)], 0.0, False),
            (Material.STOP_LINE, [np.array([sl.start, sl.end], float) for sl in layers.stop_lines],
             STOP_LINE_WIDTH_M, False),
        ]

    def window_key(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor(x / self.snap + 0.5)), int(math.floor(y / self.snap + 0.5))

    def window(self, x: float, y: float) -> GroundWindow:
        """The raster window that covers at least ``half_size - snap`` m around (x, y)."""
        key = self.window_key(x, y)
        win = self._windows.get(key)
        if win is None:
            win = self._draw(key)
            self._windows[key] = win
            while len(self._windows) > 2:
                self._windows.popitem(last=False)
        else:
            self._windows.move_to_end(key)
        return win

    def _draw(self, key: tuple[int, int]) -> GroundWindow:
        n = int(round(2 * self.half_size / self.res))
        x0 = key[0] * self.snap - self.half_size
        y0 = key[1] * self.snap - self.half_size
        raster = np.full((n, n), Material.NONE, np.uint8)
        shift = 3
        scale = (1 << shift) / self.res
        lo, hi = np.array([x0, y0]) - 1.0, np.array([x0, y0]) + 2 * self.half_size + 1.0

        def to_px(polys: list[np.ndarray]) -> list[np.ndarray]:
            out = []
            for q in polys:
                if len(q) < 2 or (q.max(0) < lo).any() or (q.min(0) > hi).any():
                    continue
                out.append(np.round((q - (x0, y0)) * scale - (1 << (shift - 1))).astype(np.int32))
            return out

        for mat, shapes, width, closed in self._layers:
            px = to_px(shapes)
            if not px:
                continue
            if width == 0.0:
                for q in px:  # one call per polygon: a multi-contour fillPoly makes holes
                    cv2.fillPoly(raster, [q], int(mat), cv2.LINE_8, shift)
            else:
                thick = max(1, int(round(width / self.res)))
                cv2.polylines(raster, px, closed, int(mat), thick, cv2.LINE_8, shift)
        raster.setflags(write=False)
        return GroundWindow(raster, x0, y0, self.res)
