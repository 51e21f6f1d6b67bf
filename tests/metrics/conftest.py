"""Shared builders for metrics tests: hand-made route records."""

from __future__ import annotations

import pytest

from metrics.records import ActorKind, Event, EventKind, RouteResult, RouteStatus

K = EventKind


def _route(
    route_id="0",
    repetition=0,
    status=RouteStatus.COMPLETED,
    events=(),
    rc=100.0,
    length=1000.0,
    town="town01",
    weather="Wet",
    daytime="Noon",
    extras=None,
    game=100.0,
):
    return RouteResult(
        route_id=route_id,
        repetition=repetition,
        status=status,
        events=tuple(events),
        route_completion=rc,
        route_length_m=length,
        duration_game_s=game,
        duration_system_s=10.0,
        town=town,
        weather=weather,
        daytime=daytime,
        extras=dict(extras or {}),
    )


def _ev(kind, t=1.0, loc=(1.0, 2.0, 0.0), other_id=None, cls=None, value=None, detail=()):
    return Event(kind, t, loc, other_id, cls, value, tuple(detail))


@pytest.fixture
def route():
    """Factory: ``route(route_id=..., events=..., rc=..., ...) -> RouteResult``."""
    return _route


@pytest.fixture
def ev():
    """Factory: ``ev(kind, t, loc, other_id, cls, value, detail) -> Event``."""
    return _ev


@pytest.fixture
def lb1_case(route, ev):
    """The issue's hand-worked route: 2 vehicle collisions, 1 red light, 10 % off-lane."""
    return route(
        events=[
            ev(K.COLLISION_VEHICLE, 3.0, (10.0, -2.5, 0.0), 12, ActorKind.VEHICLE),
            ev(K.COLLISION_VEHICLE, 30.0, (80.0, -2.5, 0.0), 13, ActorKind.VEHICLE),
            ev(K.RED_LIGHT, 50.0, (120.25, 4.0, 0.0), 42),
            ev(K.OUTSIDE_ROUTE_LANES, 99.0, (0.0, 0.0, 0.0), value=10.0,
               detail=(("distance_m", 100.0),)),
        ]
    )
