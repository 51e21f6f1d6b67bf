"""Recipe records: the junctions and roads a town is built from."""

from __future__ import annotations

from dataclasses import dataclass

from harness.world.layout import JunctionControl

KMH = 1.0 / 3.6
"""km/h -> m/s."""


@dataclass(frozen=True)
class JunctionSpec:
    """A junction of a recipe.

    Attributes:
        name: readable id, e.g. ``J12``.
        xy: centre, m.
        control: SIGNAL, STOP (all-way) or UNCONTROLLED.
        stop_arms: for UNCONTROLLED junctions, the road names whose approach
            has a stop sign (two-way stop); ignored otherwise.
        min_radius: smallest right-turn radius on a lane centre, m.
        crosswalks: paint crosswalks on arms whose road has sidewalks.
        max_turn_deg: movements turning more than this are not built (highway
            merges/diverges use 60, so no movement crosses the median).
        ring_radius: > 0 makes this a roundabout with a one-lane ring of that
            centre-line radius, m (see :mod:`harness.world.towns.roundabout`).
    """

    name: str
    xy: tuple[float, float]
    control: JunctionControl = JunctionControl.SIGNAL
    stop_arms: tuple[str, ...] = ()
    min_radius: float = 6.5
    crosswalks: bool = True
    max_turn_deg: float = 180.0
    ring_radius: float = 0.0


@dataclass(frozen=True)
class RoadSpec:
    """A road of a recipe from junction ``a`` to junction ``b``.

    Attributes:
        name: readable id, e.g. ``r7``.
        a, b: junction names at the two ends.
        via: bend points between the two junction centres, m.
        n_fwd, n_bwd: lanes a->b (right of the centre line) and b->a.
        lane_width: m.
        speed: speed limit, m/s.
        median: gap between the two directions, m (0 = painted centre line).
        shoulder: paved band between the outer lane and the curb, m (parking
            lane when >= 2.2 and ``parking``).
        sidewalk: sidewalk width on each side, m (0 = none).
        verge: unavailable (grass) band outside the sidewalk, m.
        parking: cars may be parked on the shoulders.
        bend_radius: radius of the arcs at ``via`` points, m (None = largest).
        buildings: line the road with building blocks.
    """

    name: str
    a: str
    b: str
    via: tuple[tuple[float, float], ...] = ()
    n_fwd: int = 1
    n_bwd: int = 1
    lane_width: float = 3.5
    speed: float = 30 * KMH
    median: float = 0.0
    shoulder: float = 2.5
    sidewalk: float = 3.0
    verge: float = 2.0
    parking: bool = True
    bend_radius: float | None = None
    buildings: bool = True

    def half_width(self, side: int) -> float:
        """Centre line to curb on the fwd (+1, right) or bwd (-1, left) side, m."""
        n = self.n_fwd if side > 0 else self.n_bwd
        return self.median / 2 + n * self.lane_width + (self.shoulder if n else 0.0)
