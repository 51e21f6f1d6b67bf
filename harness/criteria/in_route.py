"""InRouteTest: deviating from the route ends it (metrics spec §2.1; LB1 = LB2).

Each tick the closest of the dense-route points ``[index, index + deviation_window]``
(2-D distance; on a tie the later point) is found.

* Closer than ``deviation_max_m``: not off-route, and in the safe band when closer than
  ``deviation_safe_m``. (At or beyond ``deviation_max_m`` the safe flag keeps its value.)
* When the closest index advances, the route length between the old and the new index
  is added to the out-of-route distance if the ego is not in the safe band; more than
  ``deviation_max_route_pct`` % of the route length is off-route too.

Off-route fires ROUTE_DEVIATION (value: the out-of-route share, %) and ends the route.
"""

from __future__ import annotations

import math

from harness.criteria.base import Criterion, RouteGeometry, Tick
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind


class InRouteTest(Criterion):
    """Route deviation; ``ended`` once it fired.

    Attributes:
        index: the closest dense-route point of the window.
        out_route_distance: route length passed outside the safe band, m.
    """

    def __init__(self, route: RouteGeometry, thresholds: CriteriaThresholds = LB1_CRITERIA):
        self._route = route
        self._c = thresholds
        self.index = 0
        self.out_route_distance = 0.0
        self._in_safe_route = True

    @property
    def out_route_percentage(self) -> float:
        """Out-of-route share of the route length, %."""
        return 100.0 * self.out_route_distance / self._route.length

    def update(self, tick: Tick) -> list[Event]:
        if self.ended:
            return []
        c, r = self._c, self._route
        closest, shortest = -1, math.inf
        for i in range(self.index, min(self.index + c.deviation_window + 1, r.n)):
            d = math.hypot(tick.x - r.xs[i], tick.y - r.ys[i])
            if d <= shortest:
                closest, shortest = i, d
        off_route = True
        if shortest < c.deviation_max_m:
            off_route = False
            self._in_safe_route = shortest < c.deviation_safe_m
        if closest != self.index:
            if not self._in_safe_route:
                self.out_route_distance += r.accum[closest] - r.accum[self.index]
                if self.out_route_percentage > c.deviation_max_route_pct:
                    off_route = True
            self.index = closest
        if not off_route:
            return []
        self.ended = True
        return [
            Event(
                kind=EventKind.ROUTE_DEVIATION,
                t=tick.t,
                location=tick.location,
                value=self.out_route_percentage,
            )
        ]
