"""Collision detection: the ego against actors and layout, and background pairs.

What the ego hit is classified as a :class:`metrics.records.ActorKind`:

* VEHICLE: a background, scripted or scenario vehicle (bicycles too);
* PEDESTRIAN: a pedestrian box;
* LAYOUT: a parked car (its actor id), or a layout area of ``map.layers``: a sidewalk
  (its curb), a verge (the non-drivable "unavailable" area) or a building. Layout
  areas get ids ``SIDEWALK_ID + k``, ``VERGE_ID + k``, ``BUILDING_ID + k`` with ``k``
  the index in ``layers.sidewalks`` / ``layers.unavailable`` / ``layers.buildings``.

A contact is reported once, on the tick it starts (CARLA's collision sensor fires on
contact; the same pair is reported again only after it has separated). Candidate search
goes through spatial hashes, so the cost grows with the number of nearby things only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from harness.world.geometry import points_in_polygon, polygon_bbox
from harness.world.spatial import BoxGrid
from harness.world.state import Collision
from metrics.records import ActorKind

SIDEWALK_ID = 1_000_000
VERGE_ID = 2_000_000
BUILDING_ID = 3_000_000
"""Id bases of layout areas (actor ids stay below 1e6)."""


@dataclass(frozen=True)
class Box:
    """An oriented box on the ground: centre (m), yaw (rad), length and width (m)."""

    x: float
    y: float
    yaw: float
    length: float
    width: float

    def corners(self) -> np.ndarray:
        """(4, 2) corners, counter-clockwise from front-right."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        hl, hw = 0.5 * self.length, 0.5 * self.width
        return np.array([[self.x + c * u - s * w, self.y + s * u + c * w]
                         for u, w in ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw))])

    @property
    def radius(self) -> float:
        """Half diagonal, m."""
        return 0.5 * math.hypot(self.length, self.width)


def boxes_overlap(a: Box, b: Box) -> bool:
    """Separating-axis test of two oriented boxes (touching counts as overlap)."""
    dx, dy = b.x - a.x, b.y - a.y
    if dx * dx + dy * dy > (a.radius + b.radius) ** 2:
        return False
    ca, sa, cb, sb = math.cos(a.yaw), math.sin(a.yaw), math.cos(b.yaw), math.sin(b.yaw)
    for ux, uy in ((ca, sa), (-sa, ca), (cb, sb), (-sb, cb)):
        ra = 0.5 * (a.length * abs(ux * ca + uy * sa) + a.width * abs(-ux * sa + uy * ca))
        rb = 0.5 * (b.length * abs(ux * cb + uy * sb) + b.width * abs(-ux * sb + uy * cb))
        if abs(dx * ux + dy * uy) > ra + rb:
            return False
    return True


def contact_point(a: Box, b: Box) -> tuple[float, float]:
    """Estimate of where two overlapping boxes touch: the mean of the corners of each
    inside the other, else the midpoint of the centres."""
    ca, cb = a.corners(), b.corners()
    pts = np.concatenate([ca[points_in_polygon(ca, cb)], cb[points_in_polygon(cb, ca)]])
    if len(pts) == 0:
        return 0.5 * (a.x + b.x), 0.5 * (a.y + b.y)
    m = pts.mean(axis=0)
    return float(m[0]), float(m[1])


def _segments_cross(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Intersection points of every segment of closed polyline ``p`` (4, 2) with every
    segment of closed polygon ``q`` (K, 2) -> (M, 2)."""
    p0, p1 = p, np.roll(p, -1, axis=0)
    q0, q1 = q, np.roll(q, -1, axis=0)
    r = (p1 - p0)[:, None, :]
    s = (q1 - q0)[None, :, :]
    w = q0[None, :, :] - p0[:, None, :]
    den = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[..., 0] * s[..., 1] - w[..., 1] * s[..., 0]) / den
        u = (w[..., 0] * r[..., 1] - w[..., 1] * r[..., 0]) / den
    hit = (np.abs(den) > 1e-12) & (t >= 0) & (t <= 1) & (u >= 0) & (u <= 1)
    i, j = np.nonzero(hit)
    return p0[i] + t[i, j][:, None] * r[i, 0]


def overlap_points(box: Box, poly: np.ndarray) -> np.ndarray:
    """(K, 2) points of the overlap of ``box`` and polygon ``poly`` ((M, 2), any simple
    polygon): box corners inside it, edge crossings, its vertices inside the box; empty
    when they do not touch."""
    c = box.corners()
    inside = c[points_in_polygon(c, poly)]
    cross = _segments_cross(c, poly)
    verts = poly[points_in_polygon(poly, c)]
    return np.concatenate([inside, cross, verts])


def box_polygon_contact(box: Box, poly: np.ndarray) -> tuple[float, float] | None:
    """Where ``box`` overlaps polygon ``poly`` ((K, 2), any simple polygon), or None."""
    pts = overlap_points(box, poly)
    if len(pts) == 0:
        return None
    m = pts.mean(axis=0)
    return float(m[0]), float(m[1])


def close_pairs(xy: np.ndarray, r: float) -> list[tuple[int, int]]:
    """Sorted pairs (i < j) of (N, 2) points closer than ``r``, via a grid of cell ``r``."""
    cells: dict[tuple[int, int], list[int]] = {}
    for i, (x, y) in enumerate(xy.tolist()):
        cells.setdefault((math.floor(x / r), math.floor(y / r)), []).append(i)
    out = []
    r2 = r * r
    pts = xy.tolist()
    for (cx, cy), members in cells.items():
        for ox, oy in ((0, 0), (1, -1), (1, 0), (1, 1), (0, 1)):
            others = members if (ox, oy) == (0, 0) else cells.get((cx + ox, cy + oy))
            if not others:
                continue
            for a_i, i in enumerate(members):
                xi, yi = pts[i]
                for j in (others[a_i + 1:] if (ox, oy) == (0, 0) else others):
                    dx, dy = pts[j][0] - xi, pts[j][1] - yi
                    if dx * dx + dy * dy < r2:
                        out.append((min(i, j), max(i, j)))
    out.sort()
    return out


class LayoutIndex:
    """The town's collidable layout areas, hashed by bounding box.

    Rule: a lane's surface is never layout. With ``on_lane`` (a point -> bool test, e.g.
    ``TownMap.on_lane``), a contact with a sidewalk or verge counts only when
    part of the overlap is off every lane: where a generated curb or verge polygon reaches
    into a lane (roundabout exits, ramp tapers), a car on that lane does not hit it.
    Buildings always count.
    """

    def __init__(self, layers, on_lane: Callable[[tuple[float, float]], bool] | None = None
                 ) -> None:
        self.on_lane = on_lane
        polys: list[np.ndarray] = []
        ids: list[int] = []
        solid: list[bool] = []
        for base, areas, is_solid in ((SIDEWALK_ID, layers.sidewalks, False),
                                      (VERGE_ID, layers.unavailable, False),
                                      (BUILDING_ID, layers.buildings, True)):
            for k, area in enumerate(areas):
                polys.append(np.asarray(area.polygon, dtype=float))
                ids.append(base + k)
                solid.append(is_solid)
        self.polygons = polys
        self.ids = ids
        self.solid = solid
        boxes = np.array([polygon_bbox(p) for p in polys]).reshape(-1, 4)
        self._grid = BoxGrid(boxes, cell=20.0)

    def contacts(self, box: Box) -> list[tuple[int, bool, tuple[float, float]]]:
        """(layout id, solid, contact point) of every area ``box`` overlaps."""
        c = box.corners()
        x0, y0, x1, y1 = polygon_bbox(c)
        out = []
        for k in self._grid.query_box(x0, y0, x1, y1):
            pts = overlap_points(box, self.polygons[k])
            if len(pts) == 0:
                continue
            if (self.on_lane is not None and not self.solid[k]
                    and all(self.on_lane((float(x), float(y))) for x, y in pts)):
                continue  # the polygon only reaches into a lane: road surface
            m = pts.mean(axis=0)
            out.append((self.ids[k], self.solid[k], (float(m[0]), float(m[1]))))
        return out


@dataclass(frozen=True)
class ActorBox:
    """A collidable actor for the ego check."""

    id: int
    kind: ActorKind
    box: Box
    speed: float
    solid: bool


class EgoCollisionDetector:
    """Reports the ego's new contacts each tick (see the module docstring)."""

    def __init__(self, layout: LayoutIndex) -> None:
        self.layout = layout
        self._touching: set[int] = set()

    def reset(self) -> None:
        """Forget contacts (a new route)."""
        self._touching = set()

    def detect(self, ego: Box, ego_speed: float, ego_height: float,
               actors: list[ActorBox]) -> tuple[tuple[Collision, ...], bool]:
        """(new collisions of this tick, whether a solid thing was hit).

        ``actors`` are candidates near the ego (from a spatial index)."""
        found: list[tuple[int, ActorKind, tuple[float, float], float, bool]] = []
        for a in actors:
            if boxes_overlap(ego, a.box):
                found.append((a.id, a.kind, contact_point(ego, a.box), a.speed, a.solid))
        for lid, solid, xy in self.layout.contacts(ego):
            found.append((lid, ActorKind.LAYOUT, xy, 0.0, solid))
        now = {f[0] for f in found}
        new = tuple(
            Collision(other_id=oid, other_kind=kind, location=(xy[0], xy[1], 0.5 * ego_height),
                      ego_speed=ego_speed, other_speed=speed)
            for oid, kind, xy, speed, _ in sorted(found, key=lambda f: f[0])
            if oid not in self._touching
        )
        self._touching = now
        return new, any(f[4] for f in found)
