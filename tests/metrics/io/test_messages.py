"""CARLA messages back to events (foreign checkpoints only)."""

import math

import pytest

from metrics.io.messages import (
    MessageFormatError,
    event_from_message,
    location_of,
    offlane_metres_result_parser,
    offlane_of,
)
from metrics.records import ActorKind, EventKind
from metrics.scoring import event_message


def test_round_trip_of_our_messages():
    for kind, other_id, cls, value in [
        (EventKind.COLLISION_VEHICLE, 12, ActorKind.VEHICLE, None),
        (EventKind.COLLISION_PEDESTRIAN, 3, ActorKind.PEDESTRIAN, None),
        (EventKind.COLLISION_LAYOUT, 0, ActorKind.LAYOUT, None),
        (EventKind.RED_LIGHT, 42, None, None),
        (EventKind.STOP, 9, None, None),
        (EventKind.MIN_SPEED, None, None, 55.5),
    ]:
        from metrics.records import Event

        e = Event(kind, 1.0, (1.5, -2.25, 0.125), other_id, cls, value)
        back = event_from_message(kind.value, event_message(e))
        assert back.kind is kind and back.other_id == other_id and back.other_class == cls
        assert back.value == value
        if kind is not EventKind.MIN_SPEED:
            assert back.location == (1.5, -2.25, 0.125)


def test_offlane_and_result_parser_metres():
    msg = "Agent went outside its route lanes for about 9.0 meters (17.27% of the completed route)"
    assert offlane_of(msg) == (9.0, 17.27)
    assert offlane_metres_result_parser(msg) == 9.0
    e = event_from_message("outside_route_lanes", msg)
    assert e.value == 17.27 and dict(e.detail)["distance_m"] == 9.0
    assert all(math.isnan(c) for c in e.location)
    with pytest.raises(MessageFormatError):
        offlane_of("Agent went outside")


def test_locations_and_unknown_keys():
    assert location_of("Agent got blocked at (x=-818.649, y=5242.715, z=376.348)") == (
        -818.649, 5242.715, 376.348)
    assert location_of("Route timeout.") is None
    assert event_from_message("timestamp", "x") is None
    assert event_from_message("route_timeout", "Route timeout.").kind is EventKind.ROUTE_TIMEOUT
