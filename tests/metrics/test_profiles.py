"""Profiles hold the leaderboard tables of the metrics spec (§1.1, §2)."""

import dataclasses

import pytest

from metrics.profiles import (
    PROFILE_NAMES,
    CollisionDedupRule,
    ISForm,
    PenaltyMode,
    RouteTimeoutRule,
    UnknownProfileError,
    get_profile,
)
from metrics.records import EventKind as K


def test_names_and_lookup():
    assert PROFILE_NAMES == ("lb1", "longest6", "lb2", "lb21")
    p = get_profile("lb1")
    assert get_profile(p) is p


def test_unknown_profile_lists_choices():
    with pytest.raises(UnknownProfileError) as err:
        get_profile("lb3")
    assert "lb1, longest6, lb2, lb21" in str(err.value)


def test_lb1_factors():
    p = get_profile("lb1")
    got = {k: p.penalty(k).factor for k in (K.COLLISION_PEDESTRIAN, K.COLLISION_VEHICLE,
                                             K.COLLISION_LAYOUT, K.RED_LIGHT, K.STOP)}
    assert got == {K.COLLISION_PEDESTRIAN: 0.5, K.COLLISION_VEHICLE: 0.6,
                   K.COLLISION_LAYOUT: 0.65, K.RED_LIGHT: 0.7, K.STOP: 0.8}
    assert p.penalty(K.MIN_SPEED).mode is PenaltyMode.NONE
    assert p.penalty(K.ROUTE_DEVIATION).mode is PenaltyMode.NONE
    assert not p.perfect_status and p.form is ISForm.PRODUCT


def test_longest6_only_changes_stop():
    lb1, l6 = get_profile("lb1"), get_profile("longest6")
    assert l6.penalty(K.STOP).factor == 1.0
    for k in K:
        if k is not K.STOP:
            assert l6.penalty(k) == lb1.penalty(k)
    assert l6.criteria == lb1.criteria


def test_lb2_and_lb21_tables():
    lb2, lb21 = get_profile("lb2"), get_profile("lb21")
    assert lb2.penalty(K.SCENARIO_TIMEOUT).factor == 0.7
    assert lb2.penalty(K.YIELD_EMERGENCY).factor == 0.7
    assert lb2.penalty(K.MIN_SPEED).mode is PenaltyMode.DECREASES
    assert lb21.form is ISForm.HARMONIC and lb21.penalty(K.COLLISION_PEDESTRIAN).factor == 1.0
    assert lb2.perfect_status and lb21.perfect_status
    assert len(lb2.labels) == 15 and len(get_profile("lb1").labels) == 12
    assert len(lb2.infraction_keys) == 12 and len(get_profile("lb1").infraction_keys) == 9


def test_criteria_thresholds_differ_per_version():
    c1, c2 = get_profile("lb1").criteria, get_profile("lb2").criteria
    assert (c1.offlane_allowed_out_m, c2.offlane_allowed_out_m) == (1.3, 0.5)
    assert (c1.red_light_stop_line_half_width, c2.red_light_stop_line_half_width) == (0.4, 0.6)
    assert c1.collision.rule is CollisionDedupRule.LB1 and c1.collision.radius_m == 3.0
    assert c2.collision.rule is CollisionDedupRule.LB2 and c2.collision.radius_m == 5.0
    assert c1.timeout_rule is RouteTimeoutRule.LB1_LENGTH
    assert c2.timeout_rule is RouteTimeoutRule.LB2_SPEED_LIMIT
    assert (c1.min_speed_enabled, c2.min_speed_enabled) == (False, True)
    # int(0.8 * 1000.9 + 5) = int(805.72) = 805
    assert c1.route_timeout_lb1(1000.9) == 805.0


def test_profiles_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        get_profile("lb1").name = "x"  # type: ignore[misc]
