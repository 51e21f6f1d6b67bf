"""RouteTimeout: the route's game-time budget (metrics spec §2.3).

* LB1 (``RouteTimeoutRule.LB1_LENGTH``, the ``TimeOut`` node): a fixed budget of
  ``int(timeout_s_per_m * dense_length + timeout_initial_s)`` s.
* LB2 (``LB2_SPEED_LIMIT``, ``RouteTimeoutBehavior``): starts at ``timeout_min_s``;
  each tick the last passed point of ``[index, index + timeout_window]`` (dot-product
  test) becomes the index, and the route length gained adds
  ``gain / (speed_limit * timeout_route_perc / 100)`` s. The speed limit is
  ``TownMap.speed_limit`` of the newly passed point's lane (CARLA: the ego's current
  speed limit).

The clock starts at the first update (CARLA: the node's ``initialise``); the route times
out when more than the budget has elapsed. ROUTE_TIMEOUT fires once and ends the route.
"""

from __future__ import annotations

from typing import Any

from harness.criteria.base import Criterion, RouteGeometry, Tick
from harness.world.layout import LaneIndex
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds, RouteTimeoutRule
from metrics.records import Event, EventKind


class RouteTimeout(Criterion):
    """Route timeout; ``ended`` once it fired.

    Attributes:
        budget_s: the current time budget, s.
        index: the last passed dense-route point (LB2 rule only).
    """

    def __init__(
        self,
        route: RouteGeometry,
        dense_length_m: float,
        town_map: Any = None,
        thresholds: CriteriaThresholds = LB1_CRITERIA,
    ):
        self._route = route
        self._map = town_map
        self._c = thresholds
        self._lb2 = thresholds.timeout_rule is RouteTimeoutRule.LB2_SPEED_LIMIT
        if self._lb2 and town_map is None:
            raise ValueError("the LB2 route timeout needs the town map (speed limits)")
        if self._lb2:
            self.budget_s = float(thresholds.timeout_min_s)
        else:
            self.budget_s = thresholds.route_timeout_lb1(dense_length_m)
        self.index = 0
        self._limits: dict[LaneIndex, float] = {}
        self._t0: float | None = None

    def _speed_limit(self, lane_index: LaneIndex) -> float:
        if lane_index not in self._limits:
            self._limits[lane_index] = float(self._map.speed_limit(lane_index))
        return self._limits[lane_index]

    def update(self, tick: Tick) -> list[Event]:
        if self.ended:
            return []
        if self._t0 is None:
            self._t0 = tick.t
        if self._lb2:
            r = self._route
            new_index = r.last_passed(self.index, self._c.timeout_window, tick.x, tick.y)
            if new_index > self.index:
                gain = r.accum[new_index] - r.accum[self.index]
                limit = self._speed_limit(tuple(r.lanes[new_index]))
                self.budget_s += gain / (limit * self._c.timeout_route_perc / 100.0)
                self.index = new_index
        if tick.t - self._t0 <= self.budget_s:
            return []
        self.ended = True
        return [Event(kind=EventKind.ROUTE_TIMEOUT, t=tick.t, location=tick.location)]
