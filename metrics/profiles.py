"""Scoring profiles: the CARLA leaderboard variants as data tables, each with its source.

A profile fixes everything that differs between leaderboard versions: the infraction
penalty table and its form (product or LB2.1 harmonic), the route status vocabulary
(``Perfect`` or not), the infraction keys of a record, the global ``labels`` and the
thresholds the criteria monitors use (:class:`CriteriaThresholds`; ``harness.criteria``
imports them from here). Numbers come from the metrics specification
(``shared/spec/metrics.md``, section given per field), which cites the CARLA code.

Profiles:
    ``lb1``: Leaderboard 1.0 (penalties 0.50/0.60/0.65/0.70/0.80, LB1 criteria).
    ``longest6``: ``lb1`` with the stop penalty 1.0 (TransFuser's Longest6).
    ``lb2``: Leaderboard 2.0 (adds scenario timeout, yield to emergency vehicle,
        minimum speed in its 'decreases' form; LB2 criteria thresholds).
    ``lb21``: Leaderboard 2.1, the harmonic form ``IS = prod(1 - p/100) / (1 + sum w)``.

Use :func:`get_profile` to look one up by name.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass

from metrics.records import EventKind

# --------------------------------------------------------------------------- sources

SRC_LB1_STATS = (
    "carla-simulator/leaderboard@2165f5e (leaderboard-1.0) leaderboard/utils/statistics_manager.py"
)
SRC_LB1_ROUTE = (
    "carla-simulator/leaderboard@2165f5e (leaderboard-1.0) leaderboard/scenarios/route_scenario.py"
)
SRC_LB1_CRITERIA = (
    "carla-simulator/scenario_runner@b9c342ee (leaderboard-1.0) "
    "srunner/scenariomanager/scenarioatomics/atomic_criteria.py"
)
SRC_LONGEST6 = (
    "autonomousvision/transfuser@22b3ccd (2022) "
    "leaderboard/leaderboard/utils/statistics_manager_local.py"
)
SRC_LB2_STATS = (
    "carla-simulator/leaderboard@a87a341 (leaderboard-2.0) leaderboard/utils/statistics_manager.py"
)
SRC_LB2_ROUTE = (
    "carla-simulator/leaderboard@a87a341 (leaderboard-2.0) leaderboard/scenarios/route_scenario.py"
)
SRC_LB2_CRITERIA = (
    "carla-simulator/scenario_runner@d7bcaf0d (leaderboard-2.0) "
    "srunner/scenariomanager/scenarioatomics/atomic_criteria.py"
)
SRC_LB2_TIMER = (
    "carla-simulator/scenario_runner@d7bcaf0d (leaderboard-2.0) srunner/scenariomanager/timer.py"
)
SRC_LB21_STATS = (
    "carla-simulator/leaderboard@cfecdc8 (leaderboard-2.1) leaderboard/utils/statistics_manager.py"
)


# --------------------------------------------------------------------------- enums


class ISForm(enum.Enum):
    """How the per-route infraction score is formed (metrics spec §1.2)."""

    PRODUCT = "product"  # LB1 / LB2.0: IS = prod f_event
    HARMONIC = "harmonic"  # LB2.1: IS = prod_outside(1 - p/100) / (1 + sum w_event)


class PenaltyMode(enum.Enum):
    """How one event of a kind enters IS (LB2 ``PENALTY_VALUE_DICT`` / ``PENALTY_PERC_DICT``)."""

    FIXED = "fixed"  # product: IS *= factor; harmonic: S += factor
    INCREASES = "increases"  # percentage p: IS *= 1 - (1 - factor) * p / 100
    DECREASES = "decreases"  # percentage p (ideal 100): IS *= 1 - (1 - factor) * (1 - p/100);
    # harmonic: S += factor * (1 - p/100)
    NONE = "none"  # logged, no penalty (route_dev, blocked, timeout; min speed in LB1)


class CollisionDedupRule(enum.Enum):
    """Which collision de-duplication logic CollisionTest uses (metrics spec §2.7)."""

    LB1 = "lb1"  # same id within 5 s, or within 3 m of any remembered spot (forgot beyond 5 m)
    LB2 = "lb2"  # same id within 5 s, or within 5 m (3-D) of the last spot, or ego < 0.1 m/s


class RouteTimeoutRule(enum.Enum):
    """How the route time budget is computed (metrics spec §2.3)."""

    LB1_LENGTH = "lb1_length"  # int(0.8 s/m * dense length + 5 s)
    LB2_SPEED_LIMIT = "lb2_speed_limit"  # 300 s + dist / (speed_limit * 10 %) per passed point


class RouteLengthSource(enum.Enum):
    """Which length ``meta.route_length`` holds (metrics spec §1.6 'Which length is used')."""

    KEYPOINTS = "keypoints"  # LB1: 3-D polyline over the XML keypoints
    DENSE = "dense"  # LB2: the 1 m interpolated route, rounded to 3 digits


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True)
class PenaltyRule:
    """How events of one kind penalise IS.

    Attributes:
        kind: the event kind.
        factor: product form: the multiplicative factor (or per-unit value for the
            percentage modes, as in LB2's ``PENALTY_PERC_DICT``); harmonic form:
            the weight added to the infraction sum.
        mode: how the factor is applied.
    """

    kind: EventKind
    factor: float
    mode: PenaltyMode


@dataclass(frozen=True)
class CollisionThresholds:
    """CollisionTest de-duplication parameters (metrics spec §2.7).

    Attributes:
        rule: which logic applies.
        radius_m: a collision this close to a remembered location is ignored, m
            (LB1 ``MIN_AREA_OF_COLLISION = 3``; LB2 ``COLLISION_RADIUS = 5``).
        forget_radius_m: LB1 drops a remembered location once the ego is farther than
            this, m (``MAX_AREA_OF_COLLISION = 5``); LB2 keeps only the last location,
            so this is ``inf`` there.
        same_id_window_s: the same other actor is ignored within this game time after
            the last counted collision, s (``MAX_ID_TIME = 5``).
        min_ego_speed_mps: collisions while the ego is slower are ignored, m/s
            (LB2 ``EPSILON = 0.1``; 0 in LB1).
        distance_3d: LB2 measures the radius with 3-D ``.length()``; LB1 in 2-D.
        remember_all_locations: LB1 keeps a list of locations; LB2 only the last one.
        static_sets_last_id: LB1: static objects (id 0) never set ``last_id``.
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


@dataclass(frozen=True)
class ScoringProfile:
    """One leaderboard variant.

    Attributes:
        name: the profile's name (``lb1``, ``longest6``, ``lb2``, ``lb21``).
        description: one line for humans.
        sources: repo@commit path of every table it encodes.
        form: product or harmonic IS.
        penalties: one rule per event kind that the profile scores or logs.
        perfect_status: a completed route with no infraction is ``Perfect`` (LB2).
        score_round_digits: LB2 rounds the per-route scores (``ROUND_DIGITS_SCORE = 6``);
            None means no rounding (LB1).
        route_length: which length ``meta.route_length`` holds.
        infraction_keys: the ``infractions`` keys of a JSON record, in CARLA's order.
        labels: the global ``labels`` list of the checkpoint (§3.1 / §3.2).
        criteria: thresholds the criteria monitors read.
    """

    name: str
    description: str
    sources: tuple[str, ...]
    form: ISForm
    penalties: tuple[PenaltyRule, ...]
    perfect_status: bool
    score_round_digits: int | None
    route_length: RouteLengthSource
    infraction_keys: tuple[str, ...]
    labels: tuple[str, ...]
    criteria: CriteriaThresholds

    def penalty(self, kind: EventKind) -> PenaltyRule:
        """The rule for ``kind``; kinds the profile does not list carry no penalty."""
        for rule in self.penalties:
            if rule.kind is kind:
                return rule
        return PenaltyRule(kind, 1.0, PenaltyMode.NONE)


# --------------------------------------------------------------------------- data

_K = EventKind
_TERMINAL = (
    PenaltyRule(_K.ROUTE_DEVIATION, 1.0, PenaltyMode.NONE),
    PenaltyRule(_K.VEHICLE_BLOCKED, 1.0, PenaltyMode.NONE),
    PenaltyRule(_K.ROUTE_TIMEOUT, 1.0, PenaltyMode.NONE),
)

LB1_PENALTIES = (
    # leaderboard-1.0 statistics_manager.py PENALTY_COLLISION_PEDESTRIAN ... PENALTY_STOP
    PenaltyRule(_K.COLLISION_PEDESTRIAN, 0.50, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_VEHICLE, 0.60, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_LAYOUT, 0.65, PenaltyMode.FIXED),
    PenaltyRule(_K.RED_LIGHT, 0.70, PenaltyMode.FIXED),
    PenaltyRule(_K.STOP, 0.80, PenaltyMode.FIXED),
    # score_penalty *= (1 - percentage / 100)
    PenaltyRule(_K.OUTSIDE_ROUTE_LANES, 0.0, PenaltyMode.INCREASES),
) + _TERMINAL

LONGEST6_PENALTIES = tuple(
    # transfuser@2022 statistics_manager_local.py: PENALTY_STOP = 1.00 # 0.80
    dataclasses.replace(r, factor=1.0) if r.kind is _K.STOP else r
    for r in LB1_PENALTIES
)

LB2_PENALTIES = (
    # leaderboard-2.0 statistics_manager.py PENALTY_VALUE_DICT
    PenaltyRule(_K.COLLISION_PEDESTRIAN, 0.5, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_VEHICLE, 0.6, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_LAYOUT, 0.65, PenaltyMode.FIXED),
    PenaltyRule(_K.RED_LIGHT, 0.7, PenaltyMode.FIXED),
    PenaltyRule(_K.STOP, 0.8, PenaltyMode.FIXED),
    PenaltyRule(_K.SCENARIO_TIMEOUT, 0.7, PenaltyMode.FIXED),
    PenaltyRule(_K.YIELD_EMERGENCY, 0.7, PenaltyMode.FIXED),
    # PENALTY_PERC_DICT: OUTSIDE_ROUTE_LANES [0, 'increases'], MIN_SPEED [0.7, 'decreases']
    PenaltyRule(_K.OUTSIDE_ROUTE_LANES, 0.0, PenaltyMode.INCREASES),
    PenaltyRule(_K.MIN_SPEED, 0.7, PenaltyMode.DECREASES),
) + _TERMINAL

LB21_PENALTIES = (
    # leaderboard-2.1 statistics_manager.py PENALTY_VALUE_DICT (weights of the harmonic sum)
    PenaltyRule(_K.COLLISION_PEDESTRIAN, 1.0, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_VEHICLE, 0.7, PenaltyMode.FIXED),
    PenaltyRule(_K.COLLISION_LAYOUT, 0.6, PenaltyMode.FIXED),
    PenaltyRule(_K.RED_LIGHT, 0.4, PenaltyMode.FIXED),
    PenaltyRule(_K.STOP, 0.25, PenaltyMode.FIXED),
    PenaltyRule(_K.SCENARIO_TIMEOUT, 0.4, PenaltyMode.FIXED),
    PenaltyRule(_K.YIELD_EMERGENCY, 0.4, PenaltyMode.FIXED),
    # outside lanes multiplies (1 - p/100); min speed adds 0.4 * (1 - p/100) to the sum
    PenaltyRule(_K.OUTSIDE_ROUTE_LANES, 0.0, PenaltyMode.INCREASES),
    PenaltyRule(_K.MIN_SPEED, 0.4, PenaltyMode.DECREASES),
) + _TERMINAL

LB1_INFRACTION_KEYS = (
    # alphabetical, as json.dump(sort_keys=True) writes them (§3.1)
    "collisions_layout",
    "collisions_pedestrian",
    "collisions_vehicle",
    "outside_route_lanes",
    "red_light",
    "route_dev",
    "route_timeout",
    "stop_infraction",
    "vehicle_blocked",
)
LB2_INFRACTION_KEYS = tuple(
    sorted(
        LB1_INFRACTION_KEYS
        + ("min_speed_infractions", "scenario_timeouts", "yield_emergency_vehicle_infractions")
    )
)
LB1_LABELS = (
    # leaderboard-1.0 statistics_manager.py save_global_record
    "Avg. driving score",
    "Avg. route completion",
    "Avg. infraction penalty",
    "Collisions with pedestrians",
    "Collisions with vehicles",
    "Collisions with layout",
    "Red lights infractions",
    "Stop sign infractions",
    "Off-road infractions",
    "Route deviations",
    "Route timeouts",
    "Agent blocked",
)
LB2_LABELS = LB1_LABELS + (
    "Yield emergency vehicles infractions",
    "Scenario timeouts",
    "Min speed infractions",
)
LABEL_KEYS = (
    # the infraction key behind each label after the three scores
    "collisions_pedestrian",
    "collisions_vehicle",
    "collisions_layout",
    "red_light",
    "stop_infraction",
    "outside_route_lanes",
    "route_dev",
    "route_timeout",
    "vehicle_blocked",
    "yield_emergency_vehicle_infractions",
    "scenario_timeouts",
    "min_speed_infractions",
)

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
        forget_radius_m=float("inf"),
        same_id_window_s=5.0,
        min_ego_speed_mps=0.1,
        distance_3d=True,
        remember_all_locations=False,
        static_sets_last_id=True,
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

LB1 = ScoringProfile(
    name="lb1",
    description="CARLA Leaderboard 1.0 (Town05 Short/Long default)",
    sources=(SRC_LB1_STATS, SRC_LB1_ROUTE, SRC_LB1_CRITERIA),
    form=ISForm.PRODUCT,
    penalties=LB1_PENALTIES,
    perfect_status=False,
    score_round_digits=None,
    route_length=RouteLengthSource.KEYPOINTS,
    infraction_keys=LB1_INFRACTION_KEYS,
    labels=LB1_LABELS,
    criteria=LB1_CRITERIA,
)

LONGEST6 = dataclasses.replace(
    LB1,
    name="longest6",
    description="TransFuser Longest6: LB1 with no stop penalty (stop factor 1.0)",
    sources=(SRC_LONGEST6,) + LB1.sources,
    penalties=LONGEST6_PENALTIES,
)

LB2 = ScoringProfile(
    name="lb2",
    description="CARLA Leaderboard 2.0 (product form, min speed 'decreases')",
    sources=(SRC_LB2_STATS, SRC_LB2_ROUTE, SRC_LB2_CRITERIA, SRC_LB2_TIMER),
    form=ISForm.PRODUCT,
    penalties=LB2_PENALTIES,
    perfect_status=True,
    score_round_digits=6,
    route_length=RouteLengthSource.DENSE,
    infraction_keys=LB2_INFRACTION_KEYS,
    labels=LB2_LABELS,
    criteria=LB2_CRITERIA,
)

LB21 = dataclasses.replace(
    LB2,
    name="lb21",
    description="CARLA Leaderboard 2.1 (harmonic form)",
    sources=(SRC_LB21_STATS,) + LB2.sources[1:],
    form=ISForm.HARMONIC,
    penalties=LB21_PENALTIES,
)

PROFILES: dict[str, ScoringProfile] = {p.name: p for p in (LB1, LONGEST6, LB2, LB21)}
"""Every profile by name."""
PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)


class UnknownProfileError(KeyError):
    """Raised by :func:`get_profile` for a name that is not a profile."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


def get_profile(name: str | ScoringProfile) -> ScoringProfile:
    """The profile called ``name`` (a profile passes through unchanged).

    Raises:
        UnknownProfileError: ``name`` is not one of :data:`PROFILE_NAMES`; the message
            lists the valid names.
    """
    if isinstance(name, ScoringProfile):
        return name
    try:
        return PROFILES[name]
    except KeyError:
        raise UnknownProfileError(
            f"unknown scoring profile {name!r}; choose one of: {', '.join(PROFILE_NAMES)}"
        ) from None
