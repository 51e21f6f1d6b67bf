"""MinimumSpeedRouteTest: the ego's speed against the background traffic's (LB2 only, §2.8).

The route is split into ``min_speed_checkpoints`` equal-length parts. Each tick the last
passed point of ``[index, index + completion_window]`` becomes the index (LB2's
``WINDOWS_SIZE = 2``, the same as RouteCompletionTest's, so the profile's
``completion_window`` is used); when the progress since the last checkpoint exceeds a part's
length, the checkpoint is evaluated and the samples reset. Then, if at least one
background vehicle (``ActorClass.VEHICLE``) exists, the ego speed and the mean background
speed of the tick are added to the samples.

A checkpoint's value is ``round(mean_ego / mean_background * 100, 2)``, or 100 without
samples (or with a zero background speed). LB2 emits MIN_SPEED (value: that %) only below
100; with ``min_speed_emit_all`` (Bench2Drive) at every checkpoint. At the end of the
route the last checkpoint is evaluated too when progress is above
``min_speed_final_pct``.
"""

from __future__ import annotations

import numpy as np

from harness.criteria.base import Criterion, RouteGeometry, Tick
from harness.world.state import ActorClass
from metrics.profiles import LB2_CRITERIA, CriteriaThresholds
from metrics.records import Event, EventKind


class MinimumSpeedRouteTest(Criterion):
    """Minimum-speed checkpoints (never ends the route).

    Attributes:
        index: the last passed dense-route point.
        checkpoint_values: the value of every evaluated checkpoint, %.
    """

    def __init__(self, route: RouteGeometry, thresholds: CriteriaThresholds = LB2_CRITERIA):
        self._route = route
        self._c = thresholds
        self._part = route.length / thresholds.min_speed_checkpoints
        self.index = 0
        self.checkpoint_values: list[float] = []
        self._checkpoint_at = 0.0
        self._reset_samples()

    def _reset_samples(self) -> None:
        self._ego_sum = 0.0
        self._bg_sum = 0.0
        self._points = 0

    def update(self, tick: Tick) -> list[Event]:
        r = self._route
        self.index = r.last_passed(self.index, self._c.completion_window, tick.x, tick.y)
        events = []
        if r.accum[self.index] - self._checkpoint_at > self._part:
            events = self._evaluate(tick)
            self._checkpoint_at = r.accum[self.index]
        actors = tick.state.actors
        background = actors.speed[actors.cls == ActorClass.VEHICLE]
        if background.size:
            self._bg_sum += float(np.mean(background))
            self._ego_sum += float(tick.state.ego.speed)
            self._points += 1
        return events

    def finish(self, tick: Tick) -> list[Event]:
        progress = 100.0 * self._route.accum[self.index] / self._route.length
        if progress > self._c.min_speed_final_pct:
            return self._evaluate(tick)
        return []

    def _evaluate(self, tick: Tick) -> list[Event]:
        if self._points > 0 and self._bg_sum:
            mean_ego = self._ego_sum / self._points
            mean_bg = self._bg_sum / self._points
            value = round(mean_ego / mean_bg * 100.0, 2)
        else:
            value = 100.0
        self._reset_samples()
        self.checkpoint_values.append(value)
        if value >= 100.0 and not self._c.min_speed_emit_all:
            return []
        return [Event(kind=EventKind.MIN_SPEED, t=tick.t, location=tick.location, value=value)]
