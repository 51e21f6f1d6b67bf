"""Drawable layers and placements of a town: road, sidewalk and verge areas,
lane markings, the sidewalk graph, parking spots, spawn points, buildings.

Cross-section of a road side, from the centre line outwards: (median/2),
lanes, shoulder (parking lane), curb + sidewalk (0.15 m high), verge
(unavailable, grass), then building lots.
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from harness.world.geometry import band_polygon, convex_polygons_overlap, obb_corners
from harness.world.layout import Area, LaneIndex, LaneMarking, MarkingKind
from harness.world.spatial import BoxGrid
from harness.world.towns.builder import NetworkBuilder
from harness.world.towns.furniture import CROSSWALK_WIDTH, Furniture, has_crosswalk
from harness.world.towns.paths import offset_path, path_length, sample_path, trim_path
from harness.world.towns.specs import RoadSpec

SIDEWALK_HEIGHT = 0.15
SPAWN_SPACING = 12.0
"""Spawn points along each lane, m."""
PARK_SPACING = 6.5
"""Parking spot pitch along the curb, m."""


def town_rng(name: str, salt: str) -> np.random.Generator:
    """Deterministic generator per town and purpose (no use of ``hash``)."""
    return np.random.default_rng(zlib.crc32(f"{name}/{salt}".encode()))


def _side_band(nb: NetworkBuilder, r: RoadSpec, side: int, off0: float, off1: float) -> np.ndarray:
    """Band polygon along road ``r`` between lateral offsets off0 < off1 from
    the curb-side edge of the lanes; side +1 = right of a->b, -1 = left."""
    path = nb.road_paths[r.name]
    inner = sample_path(offset_path(path, side * off0), 2.0)
    outer = sample_path(offset_path(path, side * off1), 2.0)
    return band_polygon(inner, outer)


def _corner_bands(nb: NetworkBuilder, jname: str, band) -> list[np.ndarray]:
    """Polygons filling the corners between consecutive arms of a junction for
    a band given as ``band(arm, side) -> (off0, off1) | None``."""
    arms = nb.arms[jname]
    c = np.array(nb.jspecs[jname].xy, float)
    out = []
    for k, a in enumerate(arms):
        b = arms[(k + 1) % len(arms)]
        ba, bb = band(a, +1), band(b, -1)  # a's left side, b's right side
        if ba is None and bb is None:
            continue
        ba = ba or bb
        bb = bb or ba
        gap = (b.yaw - a.yaw) % (2 * math.pi)
        inner = nb.curb_corner(jname, k, ba[0], bb[0])
        outer = nb.curb_corner(jname, k, ba[1], bb[1])
        if gap >= math.radians(170):
            ta = tb = 0.0  # straight curb between the two mouths: aprons only
        elif inner is None or outer is None or inner[1] > a.d + 8.0 or inner[2] > b.d + 8.0:
            continue  # wide corner: the curb runs mouth to mouth, bands start there
        else:
            ta, tb = inner[1], inner[2]
            qa = c + a.n * ba[1] + a.u * ta
            qb = c - b.n * bb[1] + b.u * tb
            out.append(np.array([inner[0], qb, outer[0], qa]))
        # aprons from the corner to the mouth along each arm
        if ta < a.d:
            out.append(np.array([c + a.n * ba[0] + a.u * ta, c + a.n * ba[0] + a.u * a.d,
                                 c + a.n * ba[1] + a.u * a.d, c + a.n * ba[1] + a.u * ta]))
        if tb < b.d:
            out.append(np.array([c - b.n * bb[0] + b.u * tb, c - b.n * bb[1] + b.u * tb,
                                 c - b.n * bb[1] + b.u * b.d, c - b.n * bb[0] + b.u * b.d]))
    return out


def _sidewalk_band(arm, side):
    r = arm.road
    if r.sidewalk <= 0:
        return None
    hw = arm.hw_left if side > 0 else arm.hw_right
    return hw, hw + r.sidewalk


def _verge_band(arm, side):
    r = arm.road
    if r.verge <= 0:
        return None
    hw = (arm.hw_left if side > 0 else arm.hw_right) + r.sidewalk
    return hw, hw + r.verge


def build_areas(nb: NetworkBuilder, furn: Furniture):
    """(road, sidewalks, unavailable) area tuples."""
    road, side, verge = [], [], []
    for r in nb.roads:
        road.append(Area(_side_band(nb, r, +1, -r.half_width(-1), r.half_width(+1))))
        if r.median > 0 and r.n_fwd and r.n_bwd:  # raised central reservation
            verge.append(Area(_side_band(nb, r, +1, -r.median / 2, r.median / 2),
                              SIDEWALK_HEIGHT))
        for sgn in (+1, -1):
            hw = r.half_width(sgn)
            if r.sidewalk > 0:
                side.append(Area(_side_band(nb, r, sgn, hw, hw + r.sidewalk), SIDEWALK_HEIGHT))
            if r.verge > 0:
                verge.append(Area(_side_band(nb, r, sgn, hw + r.sidewalk,
                                             hw + r.sidewalk + r.verge)))
    for j in furn.junctions:
        road.append(Area(j.polygon))
    for jname, js in nb.jspecs.items():
        if js.ring_radius > 0:
            from harness.world.towns.roundabout import ring_areas

            ring_side, ring_un = ring_areas(nb, jname)
            side.extend(ring_side)
            verge.extend(ring_un)
            continue
        side.extend(Area(p, SIDEWALK_HEIGHT) for p in _corner_bands(nb, jname, _sidewalk_band))
        verge.extend(Area(p) for p in _corner_bands(nb, jname, _verge_band))
    return tuple(road), tuple(side), tuple(verge)


def build_markings(nb: NetworkBuilder) -> tuple[LaneMarking, ...]:
    """Centre lines (double yellow), lane dividers (dashed) and edge lines (solid)."""
    out = []
    for r in nb.roads:
        arm_a, arm_b = nb.road_arms[r.name]
        t0 = CROSSWALK_WIDTH if has_crosswalk(nb, arm_a) else 0.0
        t1 = CROSSWALK_WIDTH if has_crosswalk(nb, arm_b) else 0.0
        path = trim_path(nb.road_paths[r.name], t0, t1)

        def line(off, kind, yellow=False, _p=path):
            out.append(LaneMarking(sample_path(offset_path(_p, off), 2.0), kind, yellow))

        if r.n_fwd and r.n_bwd and r.median == 0:
            line(0.0, MarkingKind.DOUBLE_SOLID, True)
        for sgn, n in ((+1, r.n_fwd), (-1, r.n_bwd)):
            if n == 0:
                continue
            if r.median > 0 or (r.n_fwd == 0 or r.n_bwd == 0):
                line(sgn * r.median / 2, MarkingKind.SOLID, r.median > 0)
            for i in range(1, n):
                line(sgn * (r.median / 2 + i * r.lane_width), MarkingKind.DASHED)
            line(sgn * (r.median / 2 + n * r.lane_width), MarkingKind.SOLID)
    return tuple(out)


def _lane_chain_points(nb: NetworkBuilder, chain: list[LaneIndex], s_lo: float, s_hi: float,
                       step: float, lateral: float, straight_only: bool):
    """(x, y, yaw, lane) at chain arc lengths s_lo, s_lo + step, ... <= s_hi."""
    out = []
    s0 = 0.0
    s = s_lo
    for idx in chain:
        lane = nb.net.get_lane(idx)
        while s <= min(s_hi, s0 + lane.length):
            ls = s - s0
            if not straight_only or not hasattr(lane, "center"):
                p = lane.position(ls, lateral)
                out.append((float(p[0]), float(p[1]), float(lane.heading_at(ls)), idx))
            s += step
        s0 += lane.length
    return out


def _road_chains(nb: NetworkBuilder, r: RoadSpec):
    """Per direction: list of lane chains (one per lane id), a->b first."""
    chains = []
    for start_arm in nb.road_arms[r.name]:
        for idx in start_arm.out_lanes:
            chain = [idx]
            while nb.successors[chain[-1]] and chain[-1][1] != _end_node(nb, r, start_arm):
                chain.append(nb.successors[chain[-1]][0])
            chains.append((start_arm, chain))
    return chains


def _end_node(nb: NetworkBuilder, r: RoadSpec, start_arm) -> str:
    arm_a, arm_b = nb.road_arms[r.name]
    other = arm_b if start_arm is arm_a else arm_a
    return f"{other.junction}:{other.name}:in"


def build_spawns(nb: NetworkBuilder) -> np.ndarray:
    """(S, 3) x, y, yaw on every road lane, every ``SPAWN_SPACING`` m, away from
    the junction mouths; adjacent lanes are staggered by half a pitch."""
    pts = []
    for r in nb.roads:
        for _, chain in _road_chains(nb, r):
            lane_id = chain[0][2]
            total = sum(nb.net.get_lane(i).length for i in chain)
            lo = 6.0 + (SPAWN_SPACING / 2 if lane_id % 2 else 0.0)
            pts += _lane_chain_points(nb, chain, lo, total - 12.0, SPAWN_SPACING, 0.0, False)
    return np.array([p[:3] for p in pts], dtype=float).reshape(-1, 3)


def build_parking(nb: NetworkBuilder, name: str, fraction: float) -> np.ndarray:
    """(P, 3) parked-car poses in the shoulders of roads with ``parking``;
    a deterministic ``fraction`` of the possible spots is used."""
    rng = town_rng(name, "parking")
    pts = []
    for r in nb.roads:
        if not r.parking or r.shoulder < 2.2:
            continue
        for start_arm, chain in _road_chains(nb, r):
            if chain[0][2] != len(start_arm.out_lanes) - 1:
                continue  # outermost lane only
            total = sum(nb.net.get_lane(i).length for i in chain)
            lat = -(r.lane_width / 2 + r.shoulder / 2)
            cand = _lane_chain_points(nb, chain, CROSSWALK_WIDTH + 12.0, total - 20.0,
                                      PARK_SPACING, lat, True)
            keep = rng.random(len(cand)) < fraction
            pts += [c[:3] for c, k in zip(cand, keep) if k]
    return np.array(pts, dtype=float).reshape(-1, 3)


def build_buildings(nb: NetworkBuilder, name: str, keep_out: list[np.ndarray],
                    density: float = 1.0) -> tuple[Area, ...]:
    """Building lots behind the verge of roads with ``buildings``; lots that
    would touch any road, sidewalk or verge polygon or another lot are dropped."""
    rng = town_rng(name, "buildings")
    boxes = np.array([[p[:, 0].min(), p[:, 1].min(), p[:, 0].max(), p[:, 1].max()]
                      for p in keep_out])
    grid = BoxGrid(boxes, cell=25.0)
    placed: list[np.ndarray] = []
    placed_grid: dict[tuple[int, int], list[int]] = {}
    out = []
    for r in nb.roads:
        if not r.buildings:
            continue
        path = nb.road_paths[r.name]
        total = path_length(path)
        for sgn in (+1, -1):
            back = r.half_width(sgn) + r.sidewalk + r.verge + 0.5
            s = 4.0 + rng.uniform(0, 6)
            while s < total - 10:
                length = float(rng.uniform(14, 30))
                depth = float(rng.uniform(10, 22))
                height = float(rng.choice([6.0, 9.0, 12.0, 18.0, 30.0]))
                sm = s + length / 2
                if sm + length / 2 > total or rng.random() > density:
                    s += length + 4.0
                    continue
                pc, ls = _piece_at(path, sm)
                if pc.turn == 0:
                    p = pc.point(ls)
                    yaw = pc.yaw(ls)
                    rn = np.array([math.sin(yaw), -math.cos(yaw)]) * sgn
                    ctr = p + rn * (back + depth / 2)
                    box = obb_corners(ctr[0], ctr[1], yaw, length, depth)
                    if _free(box, keep_out, grid, placed, placed_grid):
                        placed_grid.setdefault(_cell(ctr), []).append(len(placed))
                        placed.append(box)
                        out.append(Area(box, height))
                s += length + float(rng.uniform(3, 8))
    return tuple(out)


def _piece_at(path, s):
    for pc in path:
        if s <= pc.length:
            return pc, s
        s -= pc.length
    return path[-1], path[-1].length


def _cell(xy) -> tuple[int, int]:
    return int(math.floor(xy[0] / 50.0)), int(math.floor(xy[1] / 50.0))


def _free(box, keep_out, grid: BoxGrid, placed, placed_grid) -> bool:
    from harness.world.geometry import points_in_polygon

    x0, y0 = box.min(axis=0)
    x1, y1 = box.max(axis=0)
    u = np.linspace(0, 1, 7)
    a, b, d = box[0], box[1], box[3]
    samples = (d[None, None, :] + (a - d)[None, None, :] * u[:, None, None]
               + (b - a)[None, None, :] * u[None, :, None]).reshape(-1, 2)
    for i in grid.query_box(x0, y0, x1, y1):
        if points_in_polygon(samples, keep_out[i]).any():
            return False
    cx, cy = _cell(box.mean(axis=0))
    for gx in (cx - 1, cx, cx + 1):
        for gy in (cy - 1, cy, cy + 1):
            for j in placed_grid.get((gx, gy), ()):
                if convex_polygons_overlap(box, placed[j]):
                    return False
    return True
