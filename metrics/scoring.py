"""Per-route scores (IS, DS, status) and CARLA's infraction messages, from typed records.

Rules (metrics spec §1.2-§1.4, sources in :mod:`metrics.profiles`):

* product form (LB1, LB2.0): ``IS = prod_events f(event)`` with ``f = factor`` for fixed
  kinds, ``1 - (1 - factor) * p/100`` for 'increases' (off-lane, factor 0) and
  ``1 - (1 - factor) * (1 - p/100)`` for 'decreases' (LB2 min speed, factor 0.7);
* harmonic form (LB2.1): ``IS = prod_outside(1 - p/100) / (1 + S)`` with
  ``S = sum w_fixed + sum w_minspeed * (1 - p/100)``;
* ``DS = max(RC * IS, 0)``; LB2 rounds RC, IS and DS to 6 digits;
* status: ``Completed`` when the route was completed, ``Perfect`` instead under LB2
  profiles when no infraction list has an entry, else the record's ``Failed - <msg>``.

Messages are made here, at the JSON edge, in CARLA's wording with coordinates rounded to
3 digits (scenario_runner ``atomic_criteria.py``; ``'Route timeout.'`` from the
leaderboard ``statistics_manager.py``). Nothing reads them back except the foreign-JSON
reader, which must (CARLA files hold nothing else).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from metrics.extras import route_extras
from metrics.profiles import ISForm, PenaltyMode, ScoringProfile, get_profile
from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus

DETAIL_DISTANCE_M = "distance_m"
"""``Event.detail`` key: metres driven off-lane, for OUTSIDE_ROUTE_LANES events (the
message's 'about {m} meters'). Without it the metres are ``p/100`` of the completed
route length (``RC/100 * L``), as OutsideRouteLanesTest's ``percentage`` defines them."""

COLLISION_TYPE_IDS: Mapping[ActorKind | None, str] = {
    # CARLA classifies by substring of type_id ('vehicle', 'walker', 'static'); we name
    # the class the same way so any CARLA-side tool classifies our messages alike.
    ActorKind.VEHICLE: "vehicle.*",
    ActorKind.PEDESTRIAN: "walker.*",
    ActorKind.LAYOUT: "static.*",
    None: "static.*",
}
_COLLISION_DEFAULT_CLASS = {
    EventKind.COLLISION_VEHICLE: ActorKind.VEHICLE,
    EventKind.COLLISION_PEDESTRIAN: ActorKind.PEDESTRIAN,
    EventKind.COLLISION_LAYOUT: ActorKind.LAYOUT,
}
_PERCENT_MODES = (PenaltyMode.INCREASES, PenaltyMode.DECREASES)


# --------------------------------------------------------------------------- IS / DS


def _percent(event: Event) -> float:
    if event.value is None:
        raise ValueError(
            f"{event.kind.value} event at t={event.t} s has no percentage value; "
            "percentage kinds must carry Event.value"
        )
    return float(event.value)


def infraction_score(events: Iterable[Event], profile: str | ScoringProfile) -> float:
    """IS of one route from its events (metrics spec §1.2), in [0, 1].

    Kinds the profile does not penalise (``PenaltyMode.NONE`` or unlisted) are skipped.
    """
    prof = get_profile(profile)
    product = 1.0
    harmonic_sum = 0.0
    for event in events:
        rule = prof.penalty(event.kind)
        if rule.mode is PenaltyMode.NONE:
            continue
        if rule.mode is PenaltyMode.INCREASES:
            # LB2 set_score_penalty 'increases'; LB1: score_penalty *= (1 - percentage/100)
            product *= 1.0 - (1.0 - rule.factor) * _percent(event) / 100.0
        elif prof.form is ISForm.PRODUCT:
            if rule.mode is PenaltyMode.FIXED:
                product *= rule.factor  # score_penalty *= PENALTY_VALUE_DICT[type]
            else:  # DECREASES, LB2.0 min speed
                product *= 1.0 - (1.0 - rule.factor) * (1.0 - _percent(event) / 100.0)
        elif rule.mode is PenaltyMode.FIXED:  # LB2.1: infraction_value += value
            harmonic_sum += rule.factor
        else:  # LB2.1 min speed weight 0.4 * (1 - p/100)
            harmonic_sum += rule.factor * (1.0 - _percent(event) / 100.0)
    if prof.form is ISForm.HARMONIC:
        product *= 1.0 / (1.0 + harmonic_sum)  # score_penalty *= 1 / (1 + infraction_value)
    return product


def driving_score(route_completion: float, infraction_score_: float) -> float:
    """``score_composed = max(score_route * score_penalty, 0.0)`` (metrics spec §1.4)."""
    return max(route_completion * infraction_score_, 0.0)


def listed_events(events: Iterable[Event], profile: str | ScoringProfile) -> list[Event]:
    """The events that appear in the record's ``infractions`` lists under ``profile``."""
    keys = set(get_profile(profile).infraction_keys)
    return [e for e in events if e.kind.value in keys]


def route_status(
    status: RouteStatus, n_infractions: int, profile: str | ScoringProfile
) -> RouteStatus:
    """The record status under ``profile`` (metrics spec §1.4).

    LB2: ``'Completed' if num_infractions > 0 else 'Perfect'`` for a completed route.
    LB1 has no ``Perfect``; a ``PERFECT`` input is reported as ``Completed`` there.
    """
    if status in (RouteStatus.COMPLETED, RouteStatus.PERFECT):
        if get_profile(profile).perfect_status and n_infractions == 0:
            return RouteStatus.PERFECT
        return RouteStatus.COMPLETED
    return status


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class ScoredRoute:
    """One scored route record: what aggregation, CSVs and tables consume.

    Built from our :class:`RouteResult` (:func:`score_result`) or from a foreign CARLA
    record (:mod:`metrics.io.leaderboard_json`).

    Attributes:
        route_id: the suite's route id (``"3"``), without prefix or repetition.
        repetition: 0-based repetition.
        status: the record's status text (CARLA's, e.g. ``"Failed - Agent got blocked"``).
        rc: route completion, % (``score_route``).
        is_: infraction score in [0, 1] (``score_penalty``).
        ds: driving score, % (``score_composed``).
        route_length_m: ``meta.route_length``, m.
        duration_game_s: ``meta.duration_game``, s.
        duration_system_s: ``meta.duration_system``, s.
        counts: number of entries per infraction key (every key of the profile).
        offlane_m: metres driven off-lane (first number of the off-lane message).
        town, weather, daytime: conditions ('' when unknown).
        locations: ``(key, x, y, z)`` of every infraction whose message has coordinates.
        extras: extra-metric values per route (see :func:`metrics.extras.route_extras`).
    """

    route_id: str
    repetition: int
    status: str
    rc: float
    is_: float
    ds: float
    route_length_m: float
    duration_game_s: float
    duration_system_s: float
    counts: tuple[tuple[str, int], ...]
    offlane_m: float = 0.0
    town: str = ""
    weather: str = ""
    daytime: str = ""
    locations: tuple[tuple[str, float, float, float], ...] = ()
    extras: tuple[tuple[str, float], ...] = ()

    @property
    def km_driven(self) -> float:
        """``RC/100 * L/1000`` km (result_parser, metrics spec §1.6)."""
        return self.rc / 100.0 * self.route_length_m / 1000.0

    def count(self, key: str) -> int:
        """Entries in the infraction list ``key`` (0 if the key is absent)."""
        return dict(self.counts).get(key, 0)

    @property
    def record_name(self) -> str:
        """``RouteScenario_<id>_rep<k>``."""
        return f"RouteScenario_{self.route_id}_rep{self.repetition}"


_COORD_KINDS = frozenset(
    {
        EventKind.COLLISION_LAYOUT,
        EventKind.COLLISION_PEDESTRIAN,
        EventKind.COLLISION_VEHICLE,
        EventKind.RED_LIGHT,
        EventKind.STOP,
        EventKind.ROUTE_DEVIATION,
        EventKind.VEHICLE_BLOCKED,
    }
)


def offlane_metres(event: Event, result: RouteResult | None = None) -> float:
    """Metres off-lane of an OUTSIDE_ROUTE_LANES event (see :data:`DETAIL_DISTANCE_M`)."""
    detail = dict(event.detail)
    if DETAIL_DISTANCE_M in detail:
        return float(detail[DETAIL_DISTANCE_M])
    if result is None:
        return 0.0
    completed_m = result.route_completion / 100.0 * result.route_length_m
    return _percent(event) / 100.0 * completed_m


def _round(x: float, digits: int | None) -> float:
    return x if digits is None else round(x, digits)


def score_result(result: RouteResult, profile: str | ScoringProfile) -> ScoredRoute:
    """Score one route record under ``profile``."""
    prof = get_profile(profile)
    listed = listed_events(result.events, prof)
    is_ = infraction_score(result.events, prof)
    rc = result.route_completion
    ds = driving_score(rc, is_)
    digits = prof.score_round_digits
    status = route_status(result.status, len(listed), prof)
    counts = {key: 0 for key in prof.infraction_keys}
    for e in listed:
        counts[e.kind.value] += 1
    offlane = sum(
        offlane_metres(e, result) for e in listed if e.kind is EventKind.OUTSIDE_ROUTE_LANES
    )
    locations = tuple(
        (e.kind.value, *(round(float(c), 3) for c in e.location))
        for e in listed
        if e.kind in _COORD_KINDS
    )
    return ScoredRoute(
        route_id=result.route_id,
        repetition=result.repetition,
        status=status.value,
        rc=_round(rc, digits),
        is_=_round(is_, digits),
        ds=_round(ds, digits),
        route_length_m=result.route_length_m,
        duration_game_s=result.duration_game_s,
        duration_system_s=result.duration_system_s,
        counts=tuple(counts.items()),
        offlane_m=offlane,
        town=result.town,
        weather=result.weather,
        daytime=result.daytime,
        locations=locations,
        extras=tuple(route_extras(result).items()),
    )


# --------------------------------------------------------------------------- messages


def _xyz(location: tuple[float, float, float]) -> str:
    x, y, z = (round(float(c), 3) for c in location)
    return f"(x={x}, y={y}, z={z})"


def _num(x: float, digits: int) -> float:
    value = round(float(x), digits)
    return 0.0 if value == 0 else value  # no "-0.0" in messages


def event_message(event: Event, result: RouteResult | None = None) -> str:
    """CARLA's infraction message for ``event`` (scenario_runner ``atomic_criteria.py``).

    ``result`` supplies the completed route length for off-lane metres when the event
    has no :data:`DETAIL_DISTANCE_M`.
    """
    k = event.kind
    oid = event.other_id if event.other_id is not None else 0  # static objects are id 0
    if k in _COLLISION_DEFAULT_CLASS:
        cls = event.other_class or _COLLISION_DEFAULT_CLASS[k]
        return (
            f"Agent collided against object with type={COLLISION_TYPE_IDS[cls]} and id={oid} "
            f"at {_xyz(event.location)}"
        )
    if k is EventKind.RED_LIGHT:
        return f"Agent ran a red light {oid} at {_xyz(event.location)}"
    if k is EventKind.STOP:
        return f"Agent ran a stop with id={oid} at {_xyz(event.location)}"
    if k is EventKind.OUTSIDE_ROUTE_LANES:
        metres = _num(offlane_metres(event, result), 3)
        return (
            f"Agent went outside its route lanes for about {metres} meters "
            f"({_num(_percent(event), 2)}% of the completed route)"
        )
    if k is EventKind.ROUTE_DEVIATION:
        return f"Agent deviated from the route at {_xyz(event.location)}"
    if k is EventKind.VEHICLE_BLOCKED:
        return f"Agent got blocked at {_xyz(event.location)}"
    if k is EventKind.ROUTE_TIMEOUT:
        return "Route timeout."  # statistics_manager.py: infractions['route_timeout']
    if k is EventKind.MIN_SPEED:
        return f"Average speed is {_num(_percent(event), 2)}% of the surrounding traffic's one"
    if k is EventKind.SCENARIO_TIMEOUT:
        return "Agent timed out a scenario"
    if k is EventKind.YIELD_EMERGENCY:
        return "Agent failed to yield to an emergency vehicle"
    raise ValueError(f"no message for event kind {k!r}")


def infraction_lists(result: RouteResult, profile: str | ScoringProfile) -> dict[str, list[str]]:
    """The record's ``infractions``: one list of messages per key of ``profile``."""
    prof = get_profile(profile)
    lists: dict[str, list[str]] = {key: [] for key in prof.infraction_keys}
    for e in listed_events(result.events, prof):
        lists[e.kind.value].append(event_message(e, result))
    return lists
