"""Where bodies are on the lane graph: per-lane sorted occupants for leader search.

Every tick the traffic manager registers each car (and the ego, crossing pedestrians
and static obstacles) on the lanes it covers; a car then finds its leader by walking
its route lane by lane with a binary search per lane, and its follower by walking back
along the lanes that lead into its lane. Rebuilding costs O(N log N), a query O(log N).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field
from typing import Any

from harness.world.junctions import JunctionManager, LaneGraph
from harness.world.layout import LaneIndex

_INF = math.inf


@dataclass(order=True)
class Occupant:
    """A body registered on a lane: longitudinal centre ``s`` (m), half length (m), speed
    along the lane (m/s) and its actor id; ``obj`` is the actor itself."""

    s: float
    id: int
    half_length: float = field(compare=False)
    speed: float = field(compare=False)
    obj: Any = field(compare=False, default=None)


class LaneOccupancy:
    """Per-lane sorted occupants, rebuilt every tick (O(N log N))."""

    def __init__(self) -> None:
        self._lanes: dict[LaneIndex, list[Occupant]] = {}
        self._keys: dict[LaneIndex, list[float]] = {}

    def rebuild(self, entries: list[tuple[LaneIndex, Occupant]]) -> None:
        """Replace the contents with ``entries`` (lane, occupant)."""
        lanes: dict[LaneIndex, list[Occupant]] = {}
        for li, occ in entries:
            lanes.setdefault(li, []).append(occ)
        for v in lanes.values():
            v.sort()
        self._lanes = lanes
        self._keys = {li: [o.s for o in v] for li, v in lanes.items()}

    def first_ahead(self, li: LaneIndex, s: float, exclude: int) -> Occupant | None:
        """The occupant of ``li`` with the smallest centre ``>= s`` other than ``exclude``."""
        occs = self._lanes.get(li)
        if not occs:
            return None
        i = bisect.bisect_left(self._keys[li], s)
        for o in occs[i:]:
            if o.id != exclude:
                return o
        return None

    def last_behind(self, li: LaneIndex, s: float, exclude: int) -> Occupant | None:
        """The occupant of ``li`` with the largest centre ``< s`` other than ``exclude``."""
        occs = self._lanes.get(li)
        if not occs:
            return None
        i = bisect.bisect_left(self._keys[li], s)
        for o in reversed(occs[:i]):
            if o.id != exclude:
                return o
        return None


def follower_along(occ: LaneOccupancy, graph: LaneGraph, li: LaneIndex, s: float,
                   exclude: int, max_back: float = 40.0) -> tuple[float, Occupant] | None:
    """The nearest occupant behind centre ``s`` of lane ``li``, searching back along the
    lanes leading into it up to ``max_back`` m: (centre distance along the graph, m,
    occupant), or None."""
    best: tuple[float, Occupant] | None = None
    frontier = [(li, s, 0.0)]
    for _ in range(3):
        nxt = []
        for lane, s_pos, d0 in frontier:
            o = occ.last_behind(lane, s_pos, exclude)
            if o is not None:
                d = d0 + s_pos - o.s
                if best is None or d < best[0]:
                    best = (d, o)
            elif d0 + s_pos < max_back:
                nxt.extend((q, graph.info(q).length + 1e-6, d0 + s_pos)
                           for q in graph.info(lane).predecessors)
        frontier = nxt
    return best


@dataclass
class TickContext:
    """What a vehicle may look at during one tick."""

    t: float
    dt: float
    graph: LaneGraph
    occupancy: LaneOccupancy
    junctions: JunctionManager
    light_state: Any  # Callable[[int], LightState]
    occupied_crosswalks: frozenset[int]
    town_map: Any
