"""OutsideRouteLanesTest: route distance driven off the lanes or against traffic (spec §2.6).

Two flags are evaluated every tick, then the dense-route points
``[index + 1, index + offlane_window]`` are checked with the dot-product test; each
passed point adds its chord from the previous index to the completed distance, and to
the wrong distance when either flag is on. ``percentage = 100 * wrong / total``.

* Outside lanes: the distance from the ego to its closest lane (``TownMap.lane_at``;
  lateral offset, plus the overshoot past the lane's ends) is more than
  ``width / 2 + offlane_allowed_out_m`` (LB1 1.3 m, LB2 0.5 m). Far from every lane
  counts as outside.
* Wrong direction: off inside junctions. When the closest lane changes: right after a
  junction, on if the lane heading and the ego yaw differ by more than
  ``wrong_lane_junction_angle_deg``; otherwise it toggles when the lane heading jumps by
  an angle in [``wrong_lane_flip_min_deg``, ``wrong_lane_flip_max_deg``]. LB1 turns it
  off on any other lane change and takes the range inclusive; LB2 leaves it unchanged and
  takes the range open.

The event (value: the percentage; detail ``distance``: the wrong metres) is emitted by
``finish`` when the wrong distance is positive: LB1 emits it at termination; LB2 keeps
one event updated, whose final value is the same.

Difference to CARLA: parking lanes (CARLA also accepts the nearest Parking lane) are not
modelled; a highway-env lane index stands for CARLA's (road_id, lane_id).
"""

from __future__ import annotations

import math
from typing import Any

from harness.criteria.base import CodeVersion, Criterion, RouteGeometry, Tick
from harness.world.layout import LaneIndex, LaneQuery
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind


class OutsideRouteLanesTest(Criterion):
    """Off-lane and wrong-direction share of the completed route (never ends the route).

    Attributes:
        index: the last passed dense-route point.
        total_distance, wrong_distance: completed and off-lane route distance, m.
        outside_lane, wrong_lane: the two flags of the last tick.
    """

    def __init__(
        self,
        route: RouteGeometry,
        town_map: Any,
        thresholds: CriteriaThresholds = LB1_CRITERIA,
        code: CodeVersion = CodeVersion.LB1,
    ):
        self._route = route
        self._map = town_map
        self._c = thresholds
        self._code = code
        self._lengths: dict[LaneIndex, float] = {}
        self.index = 0
        self.total_distance = 0.0
        self.wrong_distance = 0.0
        self.outside_lane = False
        self.wrong_lane = False
        self._last_lane: LaneIndex | None = None
        self._pre_heading: float | None = None
        self._pre_junction = False

    @property
    def percentage(self) -> float:
        """Wrong share of the completed route, % (0 before any progress)."""
        if self.total_distance <= 0.0:
            return 0.0
        return 100.0 * self.wrong_distance / self.total_distance

    def update(self, tick: Tick) -> list[Event]:
        q = tick.lane
        self.outside_lane = self._is_outside(q)
        if q is not None:
            self._update_wrong_lane(tick, q)
        active = self.outside_lane or self.wrong_lane
        r = self._route
        start = self.index
        for i in range(start + 1, min(start + self._c.offlane_window + 1, r.n)):
            if r.passed(i, tick.x, tick.y):
                d = r.distance(self.index, i)
                self.total_distance += d
                if active:
                    self.wrong_distance += d
                self.index = i
        return []

    def finish(self, tick: Tick) -> list[Event]:
        if self.wrong_distance <= 0.0:
            return []
        return [
            Event(
                kind=EventKind.OUTSIDE_ROUTE_LANES,
                t=tick.t,
                location=tick.location,
                value=self.percentage,
                detail=(("distance", self.wrong_distance),),
            )
        ]

    def _lane_length(self, lane_index: LaneIndex) -> float:
        if lane_index not in self._lengths:
            self._lengths[lane_index] = float(self._map.lane(lane_index).length)
        return self._lengths[lane_index]

    def _is_outside(self, q: LaneQuery | None) -> bool:
        if q is None:
            return True
        if q.on_lane:
            return False
        length = self._lane_length(tuple(q.lane_index))
        over = max(0.0, -q.s, q.s - length)
        return math.hypot(q.lateral, over) > 0.5 * q.width + self._c.offlane_allowed_out_m

    def _update_wrong_lane(self, tick: Tick, q: LaneQuery) -> None:
        c = self._c
        lane = tuple(q.lane_index)
        heading = math.degrees(q.heading)
        if self._pre_heading is None:  # CARLA: the waypoint at construction
            self._pre_heading, self._pre_junction = heading, tick.junction is not None
        in_junction = tick.junction is not None
        if in_junction:
            self.wrong_lane = False
        elif lane != self._last_lane:
            if self._pre_junction:
                angle = (heading - math.degrees(tick.state.ego.yaw)) % 360.0
                limit = c.wrong_lane_junction_angle_deg
                self.wrong_lane = not (angle < limit or angle > 360.0 - limit)
            else:
                angle = (self._pre_heading - heading) % 360.0
                lo, hi = c.wrong_lane_flip_min_deg, c.wrong_lane_flip_max_deg
                if self._code is CodeVersion.LB1:
                    self.wrong_lane = (not self.wrong_lane) if lo <= angle <= hi else False
                elif lo < angle < hi:
                    self.wrong_lane = not self.wrong_lane
        self._last_lane = lane
        self._pre_heading = heading
        self._pre_junction = in_junction
