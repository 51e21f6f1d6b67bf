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
from metrics.thresholds import (
    LB1_CRITERIA,
    LB2_CRITERIA,
    CollisionDedupRule,
    CollisionThresholds,
    CriteriaThresholds,
    RouteTimeoutRule,
)

__all__ = [
    "LB1",
    "LB1_CRITERIA",
    "LB2",
    "LB21",
    "LB2_CRITERIA",
    "LONGEST6",
    "PROFILES",
    "PROFILE_NAMES",
    "CollisionDedupRule",
    "CollisionThresholds",
    "CriteriaThresholds",
    "ISForm",
    "PenaltyMode",
    "PenaltyRule",
    "RouteLengthSource",
    "RouteTimeoutRule",
    "ScoringProfile",
    "UnknownProfileError",
    "get_profile",
]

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
