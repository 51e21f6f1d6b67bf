"""RunningRedLightTest: the ego's tail crossing a red light's stop line (metrics spec §2.9).

Each light's stop lines stand in for CARLA's stop waypoints (the trigger-box lane
waypoints advanced to the intersection entry). A light is checked when

* it is not the light counted last (the same light is never counted twice in a row),
* the centre of its stop lines (CARLA: the trigger-volume centre) is within
  ``red_light_distance_m`` of the ego, and it is red.

It is run when, for one of its stop lines, the ego's tail-far point
(``extent.x + red_light_tail_far_m`` behind the centre) lies on the stop line's lane, the
ego faces along that lane (forward . lane forward > 0), and the 2-D tail segment from the
tail-close point (``red_light_tail_close_fraction * extent.x`` behind) to the tail-far
point crosses the line ``+- red_light_stop_line_half_width * lane_width`` across the lane
at the stop line. The event is placed at the light, as in CARLA.

Difference to CARLA: LB1/LB2 skip the last light with ``if last_id and ...``, so a light
with id 0 could be counted twice in a row there; here ``is not None`` is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.criteria.base import Criterion, Tick
from harness.world.layout import LaneIndex, LightState
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind

Point = tuple[float, float]


@dataclass(frozen=True)
class _Gate:
    """One stop line of a light: its lane, lane forward and the line's two ends."""

    lane_index: LaneIndex
    fx: float
    fy: float
    a: Point
    b: Point


class RunningRedLightTest(Criterion):
    """Red-light infractions (never ends the route)."""

    def __init__(self, town_map: Any, thresholds: CriteriaThresholds = LB1_CRITERIA):
        self._map = town_map
        self._c = thresholds
        self._lights = tuple(town_map.traffic_lights)
        self._gates = [self._light_gates(light) for light in self._lights]
        centres = [
            np.mean([[g.a[0] + g.b[0], g.a[1] + g.b[1]] for g in gates], axis=0) / 2.0
            if gates
            else np.array([np.inf, np.inf])
            for gates in self._gates
        ]
        self._centres = np.array(centres, dtype=float).reshape(-1, 2)
        self._last_id: int | None = None

    def _light_gates(self, light: Any) -> tuple[_Gate, ...]:
        gates = []
        half_frac = self._c.red_light_stop_line_half_width
        for line in light.stop_lines:
            lane = self._map.lane(line.lane_index)
            cx, cy = (float(v) for v in lane.position(line.s, 0.0)[:2])
            heading = float(lane.heading_at(line.s))
            half = half_frac * float(lane.width_at(line.s))
            nx, ny = -math.sin(heading), math.cos(heading)  # left normal
            gates.append(
                _Gate(
                    lane_index=tuple(line.lane_index),
                    fx=math.cos(heading),
                    fy=math.sin(heading),
                    a=(cx + half * nx, cy + half * ny),
                    b=(cx - half * nx, cy - half * ny),
                )
            )
        return tuple(gates)

    def update(self, tick: Tick) -> list[Event]:
        if not self._lights:
            return []
        c = self._c
        d2 = (self._centres[:, 0] - tick.x) ** 2 + (self._centres[:, 1] - tick.y) ** 2
        near = np.flatnonzero(d2 <= c.red_light_distance_m**2)
        if near.size == 0:
            return []
        ego = tick.state.ego
        fx, fy = math.cos(ego.yaw), math.sin(ego.yaw)
        extent = 0.5 * float(ego.length)
        close_d = c.red_light_tail_close_fraction * extent
        far_d = extent + c.red_light_tail_far_m
        tail_close = (tick.x - close_d * fx, tick.y - close_d * fy)
        tail_far = (tick.x - far_d * fx, tick.y - far_d * fy)
        tail_lane: LaneIndex | None = None
        tail_queried = False
        events = []
        for i in near.tolist():
            light = self._lights[i]
            if self._last_id is not None and light.id == self._last_id:
                continue
            if tick.state.lights.get(light.id) != LightState.RED:
                continue
            for gate in self._gates[i]:
                if not tail_queried:
                    q = self._map.lane_at(np.array(tail_far))
                    tail_lane = tuple(q.lane_index) if q is not None else None
                    tail_queried = True
                if tail_lane != gate.lane_index or fx * gate.fx + fy * gate.fy <= 0.0:
                    continue
                if segments_intersect(tail_close, tail_far, gate.a, gate.b):
                    events.append(
                        Event(
                            kind=EventKind.RED_LIGHT,
                            t=tick.t,
                            location=tuple(float(v) for v in light.position),
                            other_id=int(light.id),
                        )
                    )
                    self._last_id = light.id
                    break
        return events


def _orient(p: Point, q: Point, r: Point) -> float:
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _on_segment(p: Point, q: Point, r: Point) -> bool:
    """r, collinear with p-q, lies within the segment's bounding box."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(
        p[1], q[1]
    )


def segments_intersect(p1: Point, p2: Point, q1: Point, q2: Point) -> bool:
    """Whether the closed 2-D segments p1-p2 and q1-q2 share a point (shapely's
    ``not intersection.is_empty``, as CARLA's ``is_vehicle_crossing_line``)."""
    d1 = _orient(q1, q2, p1)
    d2 = _orient(q1, q2, p2)
    d3 = _orient(p1, p2, q1)
    d4 = _orient(p1, p2, q2)
    if ((d1 > 0 > d2) or (d1 < 0 < d2)) and ((d3 > 0 > d4) or (d3 < 0 < d4)):
        return True
    return (
        (d1 == 0 and _on_segment(q1, q2, p1))
        or (d2 == 0 and _on_segment(q1, q2, p2))
        or (d3 == 0 and _on_segment(p1, p2, q1))
        or (d4 == 0 and _on_segment(p1, p2, q2))
    )
