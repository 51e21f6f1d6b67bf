"""RunningStopTest: entering a stop area and leaving it without stopping (metrics spec §2.10).

A stop sign's stop area (CARLA: its trigger volume) is, for each of its stop lines, the
stretch of ``area_length`` m of the lane before the line, scaled about its middle by
``stop_box_scale``. The ego is *affected* by a sign when the sign is close
(``stop_proximity_m``) and its look-ahead, the lane stretch of
``stop_lookahead * stop_waypoint_step_m`` m from its lane position along the lane and
its first successors (CARLA: ``waypoint.next(step)[0]``, repeated), overlaps the area.

* Untargeted: scan the signs (only when the ego faces along its lane), target the first
  affecting one, and do nothing else this tick.
* Targeted: going below ``stop_speed_mps`` completes the stop. When the sign stops
  affecting the ego, an infraction fires if the stop was not completed, then the
  target is dropped.

LB1 (``CodeVersion.LB1``): the proximity is measured from the sign to the ego; the
ego must also have been inside the (unscaled) area before leaving (``_affected_by_stop``);
the scan needs forward . lane forward > 0. LB2: proximity from the area centre to the
ego's lane position; no entry needed; scan unless forward . lane forward < -0.17; the
same sign is not penalised twice in a row (``stop_no_repeat``).

Difference to CARLA: LB1 tests entry against a box of the trigger extent around the sign
pole; here the ego must be inside the stop area itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from harness.criteria.base import CodeVersion, Criterion, Tick
from harness.world.layout import LaneIndex, LaneQuery
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind

_LB2_LANE_DOT_MIN = -0.17  # "100º, just in case" (LB2 RunningStopTest._scan_for_stop_sign)
_MAX_HOPS = 8  # successor lanes followed by the look-ahead


@dataclass(frozen=True)
class _Area:
    """One stop area: lane, scaled s-range [lo, hi], unscaled [entry_lo, entry_hi], centre."""

    lane_index: LaneIndex
    lo: float
    hi: float
    entry_lo: float
    entry_hi: float
    cx: float
    cy: float


class RunningStopTest(Criterion):
    """Stop-sign infractions (never ends the route)."""

    def __init__(
        self,
        town_map: Any,
        thresholds: CriteriaThresholds = LB1_CRITERIA,
        code: CodeVersion = CodeVersion.LB1,
    ):
        self._map = town_map
        self._c = thresholds
        self._code = code
        self._signs = tuple(town_map.stop_signs)
        self._areas = [self._sign_areas(sign) for sign in self._signs]
        self._horizon = thresholds.stop_lookahead * thresholds.stop_waypoint_step_m
        self._lane_dot_min = 0.0 if code is CodeVersion.LB1 else _LB2_LANE_DOT_MIN
        self._lengths: dict[LaneIndex, float] = {}
        # where the proximity test measures from: LB1 the sign, LB2 each area's centre
        if code is CodeVersion.LB1:
            refs = [(i, float(sg.position[0]), float(sg.position[1]))
                    for i, sg in enumerate(self._signs)]
        else:
            refs = [(i, a.cx, a.cy) for i, areas in enumerate(self._areas) for a in areas]
        self._ref_sign = np.array([r[0] for r in refs], dtype=int)
        self._ref_xy = np.array([r[1:] for r in refs], dtype=float).reshape(-1, 2)
        self._target: int | None = None
        self._stopped = False
        self._entered = False
        self._last_failed: int | None = None

    def _sign_areas(self, sign: Any) -> tuple[_Area, ...]:
        areas = []
        for line in sign.stop_lines:
            lane = self._map.lane(line.lane_index)
            mid = line.s - 0.5 * sign.area_length
            half = 0.5 * sign.area_length * self._c.stop_box_scale
            cx, cy = (float(v) for v in lane.position(mid, 0.0)[:2])
            areas.append(
                _Area(tuple(line.lane_index), mid - half, mid + half,
                      line.s - sign.area_length, line.s, cx, cy)
            )
        return tuple(areas)

    def _length(self, lane_index: LaneIndex) -> float:
        if lane_index not in self._lengths:
            self._lengths[lane_index] = float(self._map.lane(lane_index).length)
        return self._lengths[lane_index]

    def update(self, tick: Tick) -> list[Event]:
        if not self._signs:
            return []
        q = tick.lane
        if self._target is None:
            self._target = self._scan(tick, q)
            return []
        if tick.state.ego.speed < self._c.stop_speed_mps:
            self._stopped = True
        if self._code is CodeVersion.LB1 and not self._entered:
            self._entered = self._inside(q, self._target)
        if self._affected(tick, q, self._target):
            return []
        sign = self._signs[self._target]
        events = []
        failed = not self._stopped and (self._entered or self._code is CodeVersion.LB2)
        if failed and not (self._c.stop_no_repeat and self._last_failed == sign.id):
            events.append(
                Event(
                    kind=EventKind.STOP,
                    t=tick.t,
                    location=tuple(float(v) for v in sign.position),
                    other_id=int(sign.id),
                )
            )
            self._last_failed = sign.id
        self._target, self._stopped, self._entered = None, False, False
        return events

    def _scan(self, tick: Tick, q: LaneQuery | None) -> int | None:
        if q is None:
            return None
        yaw = tick.state.ego.yaw
        dot = math.cos(yaw) * math.cos(q.heading) + math.sin(yaw) * math.sin(q.heading)
        if dot <= self._lane_dot_min:
            return None
        px, py = self._reference_point(tick, q)
        d2 = (self._ref_xy[:, 0] - px) ** 2 + (self._ref_xy[:, 1] - py) ** 2
        near = self._ref_sign[d2 <= self._c.stop_proximity_m**2]
        for i in dict.fromkeys(near.tolist()):  # unique, in sign order
            if self._affected(tick, q, i):
                return i
        return None

    def _reference_point(self, tick: Tick, q: LaneQuery) -> tuple[float, float]:
        """The ego point of the proximity test: LB1 the ego, LB2 its lane position."""
        if self._code is CodeVersion.LB1:
            return tick.x, tick.y
        x, y = self._map.lane(q.lane_index).position(q.s, 0.0)[:2]
        return float(x), float(y)

    def _affected(self, tick: Tick, q: LaneQuery | None, i: int) -> bool:
        if q is None:
            return False
        proximity = self._c.stop_proximity_m
        px, py = self._reference_point(tick, q)
        if self._code is CodeVersion.LB1:
            sx, sy = self._signs[i].position[:2]
            if math.hypot(sx - px, sy - py) > proximity:
                return False
            return any(self._ahead_overlaps(q, a) for a in self._areas[i])
        return any(
            math.hypot(a.cx - px, a.cy - py) <= proximity and self._ahead_overlaps(q, a)
            for a in self._areas[i]
        )

    def _ahead_overlaps(self, q: LaneQuery, area: _Area) -> bool:
        """Whether the look-ahead stretch from the ego's lane position overlaps ``area``."""
        lane_index, s0, left = tuple(q.lane_index), float(q.s), self._horizon
        for _ in range(_MAX_HOPS):
            length = self._length(lane_index)
            s1 = min(s0 + left, length)
            if lane_index == area.lane_index and s0 < area.hi and s1 > area.lo:
                return True
            left -= max(length - s0, 0.0)
            if left <= 0.0:
                return False
            successors = self._map.successors(lane_index)
            if not successors:
                return False
            lane_index, s0 = tuple(successors[0]), 0.0
        return False

    def _inside(self, q: LaneQuery | None, i: int) -> bool:
        """LB1 ``_affected_by_stop``: the ego itself is inside a stop area of sign i."""
        if q is None or abs(q.lateral) > 0.5 * q.width:
            return False
        lane_index = tuple(q.lane_index)
        return any(
            a.lane_index == lane_index and a.entry_lo <= q.s <= a.entry_hi
            for a in self._areas[i]
        )
