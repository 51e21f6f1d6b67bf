"""AgentBlockedTest: standing still too long ends the route (metrics spec §2.2).

LB1 ``ActorSpeedAboveThresholdTest`` / LB2 ``ActorBlockedTest``: the time of the last
tick at or above ``blocked_speed_mps`` is kept (the first tick always sets it); when the
ego is slower and more than ``blocked_time_s`` of game time has passed since, a
VEHICLE_BLOCKED event fires and the route ends.

Not modelled: LB2 switches the test off while an obstacle scenario's ScenarioTimeout
runs (``blocked_off_in_scenario_timeout``); the world does not report that state.
"""

from __future__ import annotations

from harness.criteria.base import Criterion, Tick
from metrics.profiles import LB1_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind


class AgentBlockedTest(Criterion):
    """Blocked ego; ``ended`` once it fired."""

    def __init__(self, thresholds: CriteriaThresholds = LB1_CRITERIA):
        self._speed = thresholds.blocked_speed_mps
        self._max_time = thresholds.blocked_time_s
        self._last_valid: float | None = None

    def update(self, tick: Tick) -> list[Event]:
        if self.ended:
            return []
        if tick.state.ego.speed >= self._speed or self._last_valid is None:
            self._last_valid = tick.t
            return []
        if tick.t - self._last_valid <= self._max_time:
            return []
        self.ended = True
        return [Event(kind=EventKind.VEHICLE_BLOCKED, t=tick.t, location=tick.location)]
