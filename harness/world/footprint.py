"""Where an oriented box lies along a lane, for the cars' leader search (world v3).

A background car drives its lane's centre line (on a turn, up to a metre inside it), so what
it can hit is the part of another box inside its corridor: the band about the centre line
half the car's width plus a margin wide each side, widened on a turn's inside.
:func:`corridor_span` clips the box's polygon, its corners in the lane's (s, lat)
coordinates, to that band (Sutherland-Hodgman on the band's two edges) and returns the
s-range of what is left. For a straight lane it is exact; on a curved one the corners' lane
coordinates carry the curvature. CARLA's Traffic Manager does the like: its collision stage
tests the other actor's bounding-box polygon against a polygon built around its own path
(``LibCarla/source/carla/trafficmanager/CollisionStage.cpp``, boost::geometry polygons).
"""

from __future__ import annotations

import numpy as np

TURN_CUT_M = 1.0
"""How far inside a turn a car's corridor reaches beyond its centre line, m: the cars'
heading-pursuit steering cuts every turn (``scripts/lane_tracking.py`` printed, for route 1
in town01, a mean offset of 0.65 m and a maximum of 1.02 m, all of it inside the arc), so a
box on the inside of a turn is hit though it is clear of the arc (route 1, repetition 2,
J22). The outside keeps :data:`CORRIDOR_MARGIN_M` only: the car never swings wide there.
"""

CORRIDOR_MARGIN_M = 0.1
"""Added to half a car's width on each side of its centre line, m: the corridor in which
another box makes it stop (a choice, kept under 0.2 m: at J21 of ``longest6-like`` route 1
an ego stood 0.2 m clear of a turning car's box, and a wider test made the car stop for it,
and the two waited for each other until the route was blocked)."""


def _clip(poly: list[tuple[float, float]], sign: float, w: float) -> list[tuple[float, float]]:
    """The part of ``poly`` (convex, (s, lat) vertices) with ``sign * lat <= w``."""
    out: list[tuple[float, float]] = []
    n = len(poly)
    for i in range(n):
        (s0, l0), (s1, l1) = poly[i], poly[(i + 1) % n]
        in0, in1 = sign * l0 <= w, sign * l1 <= w
        if in0:
            out.append((s0, l0))
        if in0 != in1:
            f = (sign * w - l0) / (l1 - l0)
            out.append((s0 + f * (s1 - s0), sign * w))
    return out


def corridor_span(corners_sl: np.ndarray, lo: float, hi: float) -> tuple[float, float] | None:
    """The s-range (low, high), m, of the part of a convex polygon inside the band
    ``lo <= lat <= hi``, or None if no part of it is.

    Args:
        corners_sl: (N, 2) the polygon's corners in order, as (s, lat) in m.
        lo, hi: the band's edges, m (lo < hi).
    """
    poly = [(float(s), float(lat)) for s, lat in corners_sl]
    for sign, w in ((1.0, hi), (-1.0, -lo)):
        poly = _clip(poly, sign, w)
        if not poly:
            return None
    s = [p[0] for p in poly]
    return min(s), max(s)


def lane_span(info, corners: np.ndarray, half_car_width: float, lat: float,
              radius: float) -> tuple[float, float] | None:
    """(centre s, half length), m, of the part of a box in a car's corridor on a lane, or
    None when the box is not in it there.

    Args:
        info: the lane's ``LaneInfo`` (its ``lane``, ``length``, m, and ``curvature``).
        corners: (4, 2) the box's corners in order, world x, y in m.
        half_car_width: half the width of the cars on the lane, m; the corridor is that
            plus :data:`CORRIDOR_MARGIN_M` on each side of the centre line, and on a turn
            (an arc) :data:`TURN_CUT_M` more on its inside.
        lat: the box centre's lateral offset from the lane's centre line, m.
        radius: the box's half diagonal, m (a box whose centre is farther than that
            beyond the corridor is skipped without its corners).
    """
    band = half_car_width + CORRIDOR_MARGIN_M
    if abs(lat) > band + TURN_CUT_M + radius:
        return None
    lo, hi = -band, band
    if info.curvature > 1e-3 and hasattr(info.lane, "center"):  # the arc's centre: inside
        if info.lane.local_coordinates(np.asarray(info.lane.center))[1] > 0.0:
            hi += TURN_CUT_M
        else:
            lo -= TURN_CUT_M
    sl = np.array([info.lane.local_coordinates(c) for c in corners])  # (4, 2) (s, lat)
    span = corridor_span(sl, lo, hi)
    if span is None or span[1] < 0.0 or span[0] > info.length:
        return None
    return 0.5 * (span[0] + span[1]), 0.5 * (span[1] - span[0])
