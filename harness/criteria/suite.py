"""RouteCriteria: the criteria set of one route, per scoring profile (metrics spec §2, §2.4).

The monitors run every tick in the order of CARLA's ``_create_test_criteria``
(RouteCompletion, OutsideRouteLanes, Collision, RunningRedLight, RunningStop,
[MinimumSpeedRoute: LB2 only], InRoute, AgentBlocked) followed by the route timeout. The
route ends at the first tick at which one of completion, deviation, blocked or timeout
fires; all monitors still run in that tick (CARLA's parallel tree ticks every child),
and the terminal tick also runs their ``finish`` (CARLA's ``terminate``), which emits
the OUTSIDE_ROUTE_LANES event and the final minimum-speed checkpoint.

Status (leaderboard ``compute_route_statistics``): a completed route is ``Completed``
(LB2: ``Perfect`` when it has no event at all); otherwise ``Failed - <message>``, where
an externally given failure (e.g. ``Agent crashed``) is overridden by a timeout, that by
a deviation and that by a block (the order in which CARLA writes ``failure``), or plain
``Failed`` when nothing ended the route.
"""

from __future__ import annotations

from typing import Any

from harness.criteria.base import CodeVersion, Criterion, RouteGeometry, Tick
from harness.criteria.blocked import AgentBlockedTest
from harness.criteria.collision import CollisionTest
from harness.criteria.in_route import InRouteTest
from harness.criteria.min_speed import MinimumSpeedRouteTest
from harness.criteria.outside_route_lanes import OutsideRouteLanesTest
from harness.criteria.red_light import RunningRedLightTest
from harness.criteria.route_completion import RouteCompletionTest
from harness.criteria.stop_sign import RunningStopTest
from harness.criteria.timeout import RouteTimeout
from harness.world.layout import DenseRoute
from harness.world.state import WorldState
from metrics.profiles import CollisionDedupRule, CriteriaThresholds, ScoringProfile, get_profile
from metrics.records import Event, RouteStatus


def code_version(thresholds: CriteriaThresholds) -> CodeVersion:
    """The scenario_runner generation of a profile's criteria.

    The profile tables carry no explicit field for it; the collision rule (LB1 or LB2
    ``CollisionTest``) names the same generation, so it is read from there.
    """
    if thresholds.collision.rule is CollisionDedupRule.LB2:
        return CodeVersion.LB2
    return CodeVersion.LB1


class RouteCriteria:
    """Every criterion of one route.

    Args:
        profile: a profile name (``lb1``, ``longest6``, ``lb2``, ``lb21``) or profile.
        route: the dense route (``World.route``).
        town_map: the TownMap; the monitors call ``lane_at``, ``in_junction``, ``lane``,
            ``successors``, ``speed_limit``, ``traffic_lights`` and ``stop_signs``.
        route_spec: the route's RouteSpec (kept as ``self.route_spec``; the route-level
            criteria need nothing from it).

    Attributes:
        profile: the scoring profile.
        status: the terminal status once the route ended, else None.
    """

    def __init__(
        self,
        profile: str | ScoringProfile,
        route: DenseRoute,
        town_map: Any,
        route_spec: Any = None,
    ):
        self.profile = get_profile(profile)
        self.route_spec = route_spec
        self._map = town_map
        c = self.profile.criteria
        code = code_version(c)
        geometry = RouteGeometry(route)
        self.completion = RouteCompletionTest(geometry, c)
        self.outside_lanes = OutsideRouteLanesTest(geometry, town_map, c, code)
        self.deviation = InRouteTest(geometry, c)
        self.blocked = AgentBlockedTest(c)
        self.timeout = RouteTimeout(geometry, float(route.length_m), town_map, c)
        monitors: list[Criterion] = [
            self.completion,
            self.outside_lanes,
            CollisionTest(c.collision),
            RunningRedLightTest(town_map, c),
            RunningStopTest(town_map, c, code),
        ]
        if c.min_speed_enabled:
            monitors.append(MinimumSpeedRouteTest(geometry, c))
        monitors += [self.deviation, self.blocked, self.timeout]
        self._monitors = tuple(monitors)
        self._events: list[Event] = []
        self._last_tick: Tick | None = None
        self._finished = False
        self.status: RouteStatus | None = None

    @property
    def route_completion(self) -> float:
        """RC, % (100 once completed)."""
        return self.completion.percentage

    @property
    def outside_lanes_percentage(self) -> float:
        """The off-lane share of the completed route so far, %."""
        return self.outside_lanes.percentage

    @property
    def events(self) -> tuple[Event, ...]:
        """Every event so far, in time order."""
        return tuple(self._events)

    def update(self, state: WorldState) -> tuple[list[Event], RouteStatus | None]:
        """Run every monitor on the tick's state.

        Returns:
            The events of this tick and the terminal status, or None while the route
            goes on. After the route ended, returns ``([], status)`` without updating.
        """
        if self.status is not None:
            return [], self.status
        tick = Tick(state, self._map)
        self._last_tick = tick
        new: list[Event] = []
        for monitor in self._monitors:
            new.extend(monitor.update(tick))
        self._events.extend(new)
        if any(m.ended for m in (self.completion, self.deviation, self.blocked, self.timeout)):
            new.extend(self._finish())
            self.status = self._final_status(None)
        return new, self.status

    def status_at_end(self, failure: RouteStatus | None = None) -> RouteStatus:
        """The route's final status; ends the route (runs ``finish``) if still running.

        Args:
            failure: a failure from outside the criteria (``AGENT_CRASHED``,
                ``SIMULATION_CRASHED`` ...), used when no criterion explains the end.
        """
        if failure is not None and not failure.failed:
            raise ValueError(f"external failure must be a Failed status, got {failure.value!r}")
        self._finish()
        self.status = self._final_status(failure)
        return self.status

    def _finish(self) -> list[Event]:
        if self._finished or self._last_tick is None:
            self._finished = True
            return []
        self._finished = True
        new: list[Event] = []
        for monitor in self._monitors:
            new.extend(monitor.finish(self._last_tick))
        self._events.extend(new)
        return new

    def _final_status(self, failure: RouteStatus | None) -> RouteStatus:
        if self.completion.completed:
            if self.profile.perfect_status and not self._events:
                return RouteStatus.PERFECT
            return RouteStatus.COMPLETED
        if self.timeout.ended:
            failure = RouteStatus.AGENT_TIMED_OUT
        if self.deviation.ended:
            failure = RouteStatus.ROUTE_DEVIATION
        if self.blocked.ended:
            failure = RouteStatus.AGENT_BLOCKED
        return failure if failure is not None else RouteStatus.FAILED
