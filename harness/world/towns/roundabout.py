"""Roundabouts: a one-lane ring driven counter-clockwise (right-hand traffic).

For an arm at outward angle phi the ring has an exit node at phi - BETA
(``J:ring:N:x``) and an entry node at phi + BETA (``J:ring:N:e``). Ring lanes
are ``CircularLane`` arcs entry_k -> exit_{k+1} and exit_k -> entry_k; an entry
connector runs from the arm's in-lane to entry_k, an exit connector from
exit_k to the arm's out-lane (straight run-in plus arc, see
:func:`harness.world.towns.paths.connector_path`). All of them belong to the
roundabout junction (UNCONTROLLED: entering traffic yields to the ring).
"""

from __future__ import annotations

import math

import numpy as np

from harness.world.layout import Area
from harness.world.towns.builder import road_priority
from harness.world.towns.paths import Piece, connector_path

BETA = math.radians(30)
"""Angular offset of the ring's entry / exit points from an arm's axis."""
RING_WIDTH = 5.0
"""Ring lane width, m."""
ENTRY_LENGTH = 12.0
"""Straight run from the arm mouth to the ring's outer edge, m."""
RING_SPEED = 25 / 3.6
"""Speed limit on the ring and its connectors, m/s."""
RING_PRIORITY = 10
"""highway-env lane priority of ring lanes (above every road: the ring has way)."""


def ring_mouth(js, arm) -> float:
    """Mouth distance of a roundabout arm (one lane each way)."""
    if arm.n_in > 1 or arm.n_out > 1:
        raise ValueError(f"roundabout {js.name}: arm road {arm.road.name} must have one lane "
                         "per direction")
    if js.ring_radius * math.sin(BETA) < arm.lane_offset(0) + 3.0:
        raise ValueError(f"roundabout {js.name}: ring radius {js.ring_radius} m is too small")
    return js.ring_radius + RING_WIDTH / 2 + ENTRY_LENGTH


def _ring_piece(c: np.ndarray, r: float, phi0: float, phi1: float) -> Piece:
    dphi = (phi1 - phi0) % (2 * math.pi)
    p = c + r * np.array([math.cos(phi0), math.sin(phi0)])
    return Piece((float(p[0]), float(p[1])), phi0 + math.pi / 2, r * dphi, r, 1)


def build_ring(nb, jname: str) -> None:
    """Add ring lanes and entry / exit connectors of roundabout ``jname`` to ``nb``."""
    js = nb.jspecs[jname]
    arms = nb.arms[jname]
    c = np.array(js.xy, float)
    r = js.ring_radius
    speed = min([RING_SPEED] + [a.road.speed for a in arms])
    angles = [a.yaw for a in arms]
    for k in range(len(arms)):
        gap = (angles[(k + 1) % len(arms)] - angles[k]) % (2 * math.pi)
        if gap < 2 * BETA + math.radians(15):
            raise ValueError(f"roundabout {jname}: arms {arms[k].name} and "
                             f"{arms[(k + 1) % len(arms)].name} are too close")
    x_node = [f"{jname}:ring:{a.name}:x" for a in arms]
    e_node = [f"{jname}:ring:{a.name}:e" for a in arms]
    ring_lanes = {}
    for k in range(len(arms)):
        nxt = (k + 1) % len(arms)
        across = _ring_piece(c, r, angles[k] - BETA, angles[k] + BETA)
        onward = _ring_piece(c, r, angles[k] + BETA, angles[nxt] - BETA)
        ring_lanes[("across", k)] = nb._add_chain([x_node[k], e_node[k]], [[across]], RING_WIDTH,
                                                  speed, ("junction", jname), RING_PRIORITY)[0]
        ring_lanes[("onward", k)] = nb._add_chain([e_node[k], x_node[nxt]], [[onward]], RING_WIDTH,
                                                  speed, ("junction", jname), RING_PRIORITY)[0]
    for k, a in enumerate(arms):
        prv = (k - 1) % len(arms)
        # ring continuity
        nb.successors[ring_lanes[("across", k)][-1]].append(ring_lanes[("onward", k)][0])
        nb.successors[ring_lanes[("onward", prv)][-1]].append(ring_lanes[("across", k)][0])
        phi_e, phi_x = angles[k] + BETA, angles[k] - BETA
        if a.n_in:
            p_in = c + a.u * a.d + a.n * a.lane_offset(0)
            p_e = c + r * np.array([math.cos(phi_e), math.sin(phi_e)])
            path = connector_path(p_in, a.yaw + math.pi, p_e, phi_e + math.pi / 2)
            tag = f"{jname}:{a.name}0>ring"
            nodes = [a.in_lanes[0][1], *[f"{tag}:{i}" for i in range(len(path) - 1)], e_node[k]]
            lanes = nb._add_chain(nodes, [path], a.road.lane_width, speed, ("junction", jname),
                                  road_priority(a.road.speed))[0]
            nb.successors[a.in_lanes[0]].append(lanes[0])
            nb.successors[lanes[-1]].append(ring_lanes[("onward", k)][0])
        if a.n_out:
            p_x = c + r * np.array([math.cos(phi_x), math.sin(phi_x)])
            p_out = c + a.u * a.d - a.n * a.lane_offset(0)
            path = connector_path(p_x, phi_x + math.pi / 2, p_out, a.yaw)
            tag = f"{jname}:ring>{a.name}0"
            nodes = [x_node[k], *[f"{tag}:{i}" for i in range(len(path) - 1)], a.out_lanes[0][0]]
            lanes = nb._add_chain(nodes, [path], a.road.lane_width, speed, ("junction", jname),
                                  RING_PRIORITY)[0]
            nb.successors[ring_lanes[("onward", prv)][-1]].append(lanes[0])
            nb.successors[lanes[-1]].append(a.out_lanes[0])


ARC_STEP = math.radians(6)
"""Angular step of drawn ring arcs."""


def _arc(c, radius, a0, a1, step=ARC_STEP) -> list[np.ndarray]:
    span = (a1 - a0) % (2 * math.pi)
    n = max(2, int(span / step) + 1)
    return [c + radius * np.array([math.cos(a0 + span * i / (n - 1)),
                                   math.sin(a0 + span * i / (n - 1))]) for i in range(n)]


def _edge_angle(radius: float, lateral: float) -> float:
    return math.asin(min(0.99, lateral / radius))


def ring_polygon(nb, jname: str) -> np.ndarray:
    """Junction box of a roundabout: arm mouths joined by the ring's outer edge."""
    js = nb.jspecs[jname]
    arms = nb.arms[jname]
    c = np.array(js.xy, float)
    ro = js.ring_radius + RING_WIDTH / 2
    pts = []
    for k, a in enumerate(arms):
        b = arms[(k + 1) % len(arms)]
        pts.append(c + a.u * a.d - a.n * a.hw_right)
        pts.append(c + a.u * a.d + a.n * a.hw_left)
        pts += _arc(c, ro, a.yaw + _edge_angle(ro, a.hw_left), b.yaw - _edge_angle(ro, b.hw_right))
    # keyhole around the central island, so that even-odd tests exclude it
    last = pts[-1] - c
    th = math.atan2(last[1], last[0])
    ri = js.ring_radius - RING_WIDTH / 2
    hole = [c + ri * np.array([math.cos(th - t), math.sin(th - t)])
            for t in np.linspace(0.0, 2 * math.pi, 61)]
    return np.array(pts + hole + [pts[-1]])


def ring_areas(nb, jname: str) -> tuple[list[Area], list[Area]]:
    """(sidewalk areas, unavailable areas) of a roundabout: the ring sidewalk
    between arms, the arms' sidewalk aprons, and the central island."""
    js = nb.jspecs[jname]
    arms = nb.arms[jname]
    c = np.array(js.xy, float)
    ro = js.ring_radius + RING_WIDTH / 2
    side, un = [], []
    island = np.array(_arc(c, js.ring_radius - RING_WIDTH / 2 - 0.3, 0.0, 2 * math.pi - 1e-3))
    un.append(Area(island, 0.15))
    for k, a in enumerate(arms):
        b = arms[(k + 1) % len(arms)]
        sw = max(a.road.sidewalk, b.road.sidewalk)
        if sw <= 0:
            continue
        a0 = a.yaw + _edge_angle(ro, a.hw_left)
        a1 = b.yaw - _edge_angle(ro, b.hw_right)
        inner = _arc(c, ro, a0, a1)
        outer = _arc(c, ro + sw, a0, a1)
        side.append(Area(np.array(inner + outer[::-1]), 0.15))
        for arm, sgn, hw in ((a, 1.0, a.hw_left), (b, -1.0, b.hw_right)):
            t0 = math.sqrt(max(ro * ro - hw * hw, 0.0))
            q = [c + arm.u * t0 + sgn * arm.n * hw, c + arm.u * arm.d + sgn * arm.n * hw,
                 c + arm.u * arm.d + sgn * arm.n * (hw + sw),
                 c + arm.u * t0 + sgn * arm.n * (hw + sw)]
            side.append(Area(np.array(q), 0.15))
    return side, un


def ring_corner_xy(nb, jname: str, k: int) -> np.ndarray:
    """Sidewalk graph corner between arm k and k+1: mid-angle on the ring sidewalk."""
    js = nb.jspecs[jname]
    arms = nb.arms[jname]
    a, b = arms[k], arms[(k + 1) % len(arms)]
    sw = max(a.road.sidewalk, b.road.sidewalk)
    mid = a.yaw + ((b.yaw - a.yaw) % (2 * math.pi)) / 2
    rad = js.ring_radius + RING_WIDTH / 2 + sw / 2
    return np.array(js.xy, float) + rad * np.array([math.cos(mid), math.sin(mid)])
