"""RouteCompletionTest: how far along the dense route the ego got (metrics spec §2.5).

Each tick the points ``[index, index + completion_window]`` are checked with the
dot-product test; the last passed one becomes the index and
``RC = 100 * accum[index] / accum[-1]``. The ego can therefore never be credited with
more than ``completion_window`` points per tick, however far it jumps. LB2 rounds RC to
2 digits every tick. The route is completed when ``RC > completion_pct`` and the ego is
closer than ``completion_distance_m`` to the last point; RC is then 100.

Difference to CARLA: LB1 takes the forward vector from ``map.get_waypoint(point)``, LB2
from the route transform; both use the route's yaw here.
"""

from __future__ import annotations

import math

from harness.criteria.base import Criterion, RouteGeometry, Tick
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event


class RouteCompletionTest(Criterion):
    """Route completion; ``ended`` (= ``completed``) ends the route as completed.

    Attributes:
        index: the last passed dense-route point.
        percentage: RC, %.
        completed: the target was reached.
    """

    def __init__(self, route: RouteGeometry, thresholds: CriteriaThresholds = LB1_CRITERIA):
        self._route = route
        self._window = thresholds.completion_window
        self._pct = thresholds.completion_pct
        self._dist = thresholds.completion_distance_m
        self._digits = thresholds.completion_round_digits
        self.index = 0
        self.percentage = 0.0
        self.completed = False

    def update(self, tick: Tick) -> list[Event]:
        if self.completed:
            return []
        r = self._route
        new_index = r.last_passed(self.index, self._window, tick.x, tick.y)
        if r.passed(new_index, tick.x, tick.y):
            self.index = new_index
            self.percentage = 100.0 * r.accum[new_index] / r.length
        if self._digits is not None:
            self.percentage = round(self.percentage, self._digits)
        to_end = math.hypot(tick.x - r.xs[-1], tick.y - r.ys[-1])
        if self.percentage > self._pct and to_end < self._dist:
            self.completed = self.ended = True
            self.percentage = 100.0
        return []
