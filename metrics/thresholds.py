"""Thresholds of the criteria monitors, per leaderboard version (metrics spec §2).

``harness.criteria`` reads these (through :mod:`metrics.profiles`, which re-exports every
name here and attaches one :class:`CriteriaThresholds` to each scoring profile). Values
come from the spec, which cites the CARLA code:
carla-simulator/scenario_runner@b9c342ee (leaderboard-1.0) and @d7bcaf0d (leaderboard-2.0)
``srunner/scenariomanager/scenarioatomics/atomic_criteria.py`` and ``timer.py``;
carla-simulator/leaderboard@2165f5e / @a87a341 ``leaderboard/scenarios/route_scenario.py``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


class CollisionDedupRule(enum.Enum):
    """Which collision de-duplication logic CollisionTest uses (metrics spec §2.7)."""

    LB1 = "lb1"  # same id within 5 s, or within 3 m of any remembered spot (forgot beyond 5 m)
    LB2 = "lb2"  # same id within 5 s, or within 5 m (3-D) of the last spot, or ego < 0.1 m/s


class RouteTimeoutRule(enum.Enum):
    """How the route time budget is computed (metrics spec §2.3)."""

    LB1_LENGTH = "lb1_length"  # int(0.8 s/m * dense length + 5 s)
    LB2_SPEED_LIMIT = "lb2_speed_limit"  # 300 s + dist / (speed_limit * 10 %) per passed point


@dataclass(frozen=True)
class CollisionThresholds:
    """CollisionTest de-duplication parameters (metrics spec §2.7).

    Attributes:
        rule: which logic applies.
        radius_m: a collision this close to a remembered location is ignored, m
            (LB1 ``MIN_AREA_OF_COLLISION = 3``; LB2 ``COLLISION_RADIUS = 5``).
        forget_radius_m: LB1 drops a remembered location once the ego is farther than
            this, m (LB1 ``MAX_AREA_OF_COLLISION = 5``; LB2 clears its single last
            location in ``update()`` once the ego is farther than ``COLLISION_RADIUS = 5``).
        same_id_window_s: the same other actor is ignored within this game time after
            the last counted collision, s (``MAX_ID_TIME = 5``).
        min_ego_speed_mps: collisions while the ego is slower are ignored, m/s
            (LB2 ``EPSILON = 0.1``; 0 in LB1).
        distance_3d: LB2 measures the radius with 3-D ``.length()``; LB1 in 2-D.
        remember_all_locations: LB1 keeps a list of locations; LB2 only the last one.
        static_sets_last_id: whether static objects (id 0) set ``last_id``; False in
            both LB1 and LB2 (``if event.other_actor.id != 0`` guards it in both).
        register_before_classify: LB2 registers location/id/time before classifying,
            so an unknown type still suppresses later events.
    """

    rule: CollisionDedupRule
    radius_m: float
    forget_radius_m: float
    same_id_window_s: float
    min_ego_speed_mps: float
    distance_3d: bool
    remember_all_locations: bool
    static_sets_last_id: bool
    register_before_classify: bool


@dataclass(frozen=True)
class CriteriaThresholds:
    """Every threshold of the criteria monitors, per profile (metrics spec §2).

    Attributes:
        frame_rate_hz: simulation rate, Hz (§2, ``frame_rate = 20.0``).
        completion_window: RouteCompletionTest checks points [i, i + window] (§2.5).
        completion_pct: completed when RC is above this, % (§2.5).
        completion_distance_m: ... and the ego is closer than this to the end, m.
        completion_round_digits: LB2 rounds RC to 2 digits each tick; None in LB1.
        deviation_max_m: InRouteTest ``offroad_max``, m (§2.1).
        deviation_safe_m: ``offroad_min``: within this the ego is in the safe band, m.
        deviation_max_route_pct: more than this % of the route outside the safe band
            is a deviation.
        deviation_window: InRouteTest ``WINDOWS_SIZE`` (points [i, i + 5]).
        blocked_speed_mps: below this speed the blocked timer runs, m/s (§2.2).
        blocked_time_s: blocked for more than this game time ends the route, s.
        blocked_off_in_scenario_timeout: LB2 switches ActorBlockedTest off while an
            obstacle scenario's ScenarioTimeout runs.
        timeout_rule: how the route time budget is computed (§2.3).
        timeout_s_per_m: LB1 ``SECONDS_GIVEN_PER_METERS``, s/m.
        timeout_initial_s: LB1 ``INITIAL_SECONDS_DELAY``, s.
        timeout_min_s: LB2 ``MIN_TIMEOUT``, s.
        timeout_route_perc: LB2 ``TIMEOUT_ROUTE_PERC``, % of the speed limit.
        timeout_window: LB2 ``_wsize`` (points [i, i + 3] checked).
        offlane_allowed_out_m: off-lane when farther than lane_width/2 plus this, m
            (§2.6, ``ALLOWED_OUT_DISTANCE``).
        offlane_window: OutsideRouteLanesTest checks route points [i, i + window].
        wrong_lane_junction_angle_deg: leaving a junction, wrong direction when the
            yaw difference to the lane is beyond this, deg.
        wrong_lane_flip_min_deg, wrong_lane_flip_max_deg: outside junctions, the
            wrong-direction flag toggles when the lane yaw jumps into this range, deg.
        offlane_event_on_terminate: LB1 emits the OUTSIDE_ROUTE_LANES event only at the
            end of the route; LB2 keeps it updated.
        collision: collision de-duplication (§2.7).
        red_light_distance_m: lights farther than this from the ego are skipped, m (§2.9).
        red_light_stop_line_half_width: the stop line spans +- this fraction of the lane
            width (LB1 0.4, LB2 0.6).
        red_light_tail_far_m: the tail-far point is extent.x plus this behind the
            centre, m.
        red_light_tail_close_fraction: the tail-close point is this fraction of
            extent.x behind the centre.
        stop_proximity_m: stop signs are scanned within this distance, m (§2.10).
        stop_speed_mps: the stop is respected when speed goes below this, m/s.
        stop_waypoint_step_m: look-ahead waypoint spacing, m.
        stop_lookahead: number of look-ahead waypoints.
        stop_box_scale: the trigger box is scaled by this.
        stop_no_repeat: the same sign is never penalised twice in a row (LB2).
        min_speed_enabled: MinimumSpeedRouteTest runs (LB2 only, §2.8).
        min_speed_checkpoints: equal-length route parts.
        min_speed_emit_all: emit an event at every checkpoint (Bench2Drive), not only
            below 100 %.
        min_speed_final_pct: at termination the last checkpoint is also evaluated if
            progress is above this, %.
        scenario_timeout_s: LB2 obstacle/flow scenarios time out after this, s
            (§2.11); None in LB1 (no ScenarioTimeoutTest).
        yield_emergency_enabled: YieldToEmergencyVehicleTest exists (LB2).
    """

    collision: CollisionThresholds
    offlane_allowed_out_m: float
    red_light_stop_line_half_width: float
    timeout_rule: RouteTimeoutRule
    min_speed_enabled: bool
    completion_round_digits: int | None
    offlane_event_on_terminate: bool
    blocked_off_in_scenario_timeout: bool
    stop_proximity_m: float
    stop_waypoint_step_m: float
    stop_lookahead: int
    stop_box_scale: float
    stop_no_repeat: bool
    scenario_timeout_s: float | None
    yield_emergency_enabled: bool
    frame_rate_hz: float = 20.0
    completion_window: int = 2
    completion_pct: float = 99.0
    completion_distance_m: float = 10.0
    deviation_max_m: float = 30.0
    deviation_safe_m: float = 15.0
    deviation_max_route_pct: float = 30.0
    deviation_window: int = 5
    blocked_speed_mps: float = 0.1
    blocked_time_s: float = 180.0
    timeout_s_per_m: float = 0.8
    timeout_initial_s: float = 5.0
    timeout_min_s: float = 300.0
    timeout_route_perc: float = 10.0
    timeout_window: int = 3
    offlane_window: int = 3
    wrong_lane_junction_angle_deg: float = 120.0
    wrong_lane_flip_min_deg: float = 150.0
    wrong_lane_flip_max_deg: float = 210.0
    red_light_distance_m: float = 15.0
    red_light_tail_far_m: float = 1.0
    red_light_tail_close_fraction: float = 0.8
    stop_speed_mps: float = 0.1
    min_speed_checkpoints: int = 4
    min_speed_emit_all: bool = False
    min_speed_final_pct: float = 95.0

    def route_timeout_lb1(self, dense_length_m: float) -> float:
        """LB1 route time budget, s: ``int(0.8 * length + 5)`` (§2.3, _estimate_route_timeout)."""
        return float(int(self.timeout_s_per_m * dense_length_m + self.timeout_initial_s))


LB1_CRITERIA = CriteriaThresholds(
    collision=CollisionThresholds(
        rule=CollisionDedupRule.LB1,
        radius_m=3.0,
        forget_radius_m=5.0,
        same_id_window_s=5.0,
        min_ego_speed_mps=0.0,
        distance_3d=False,
        remember_all_locations=True,
        static_sets_last_id=False,
        register_before_classify=False,
    ),
    offlane_allowed_out_m=1.3,
    red_light_stop_line_half_width=0.4,
    timeout_rule=RouteTimeoutRule.LB1_LENGTH,
    min_speed_enabled=False,
    completion_round_digits=None,
    offlane_event_on_terminate=True,
    blocked_off_in_scenario_timeout=False,
    stop_proximity_m=50.0,
    stop_waypoint_step_m=1.0,
    stop_lookahead=20,
    stop_box_scale=1.0,
    stop_no_repeat=False,
    scenario_timeout_s=None,
    yield_emergency_enabled=False,
)

LB2_CRITERIA = CriteriaThresholds(
    collision=CollisionThresholds(
        rule=CollisionDedupRule.LB2,
        radius_m=5.0,
        forget_radius_m=5.0,
        same_id_window_s=5.0,
        min_ego_speed_mps=0.1,
        distance_3d=True,
        remember_all_locations=False,
        static_sets_last_id=False,
        register_before_classify=True,
    ),
    offlane_allowed_out_m=0.5,
    red_light_stop_line_half_width=0.6,
    timeout_rule=RouteTimeoutRule.LB2_SPEED_LIMIT,
    min_speed_enabled=True,
    completion_round_digits=2,
    offlane_event_on_terminate=False,
    blocked_off_in_scenario_timeout=True,
    stop_proximity_m=4.0,
    stop_waypoint_step_m=0.5,
    stop_lookahead=8,
    stop_box_scale=1.2,
    stop_no_repeat=True,
    scenario_timeout_s=240.0,
    yield_emergency_enabled=True,
)
