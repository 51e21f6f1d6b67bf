"""Reading CARLA infraction messages back into events: for foreign checkpoints only.

Our own ``results.json`` round-trips through typed events (``_ib``); a checkpoint written
by CARLA holds nothing but messages, so re-scoring one needs the numbers in them, which
is what TransFuser's ``tools/result_parser.py`` does too (first float of the off-lane
message; coordinates from ``(x=…, y=…, z=…)``). Formats: scenario_runner
``atomic_criteria.py`` (LB1 b9c342ee, LB2 d7bcaf0d).
"""

from __future__ import annotations

import math
import re

from metrics.records import ActorKind, Event, EventKind
from metrics.scoring import DETAIL_DISTANCE_M

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_COORDS = re.compile(rf"\(x=({_FLOAT}), y=({_FLOAT}), z=({_FLOAT})")
_OFFLANE = re.compile(rf"for about ({_FLOAT}) meters \(({_FLOAT})% of the completed route\)")
_MIN_SPEED = re.compile(rf"Average (?:agent )?speed is ({_FLOAT})%?")
_COLLISION = re.compile(r"with type=(\S+) and id=(-?\d+)")
_RED_LIGHT = re.compile(r"red light (-?\d+)")
_STOP = re.compile(r"stop with id=(-?\d+)")
_FIRST_FLOAT = re.compile(r"\d+\.\d+")

NO_LOCATION = (math.nan, math.nan, math.nan)
"""Location of an event whose message has no coordinates."""

_KINDS = {k.value: k for k in EventKind}


class MessageFormatError(ValueError):
    """A message lacks a number the score needs (e.g. the off-lane percentage)."""


def location_of(message: str) -> tuple[float, float, float] | None:
    """The ``(x, y, z)`` of a message, or None if it has no coordinates."""
    m = _COORDS.search(message)
    return None if m is None else (float(m[1]), float(m[2]), float(m[3]))


def offlane_of(message: str) -> tuple[float, float]:
    """``(metres, percent)`` of an off-lane message.

    Raises:
        MessageFormatError: the message is not in CARLA's off-lane format.
    """
    m = _OFFLANE.search(message)
    if m is None:
        raise MessageFormatError(f"cannot read the off-lane percentage from {message!r}")
    return float(m[1]), float(m[2])


def offlane_metres_result_parser(message: str) -> float:
    """Metres off-lane as result_parser reads them: the first ``\\d+.\\d+`` in the message."""
    m = _FIRST_FLOAT.search(message)
    return float(m[0]) if m else 0.0


def _collision_class(type_id: str) -> ActorKind | None:
    # CollisionTest: 'static'/'traffic' (not 'sidewalk') -> layout, 'vehicle', 'walker'
    if ("static" in type_id or "traffic" in type_id) and "sidewalk" not in type_id:
        return ActorKind.LAYOUT
    if "vehicle" in type_id:
        return ActorKind.VEHICLE
    if "walker" in type_id:
        return ActorKind.PEDESTRIAN
    return None


def event_from_message(key: str, message: str) -> Event | None:
    """The event behind one entry of ``infractions[key]``; None for an unknown key.

    Times are unknown in a checkpoint and set to NaN; locations without coordinates are
    :data:`NO_LOCATION`.

    Raises:
        MessageFormatError: a percentage kind whose message has no readable percentage.
    """
    kind = _KINDS.get(key)
    if kind is None:
        return None
    loc = location_of(message) or NO_LOCATION
    other_id: int | None = None
    other_class: ActorKind | None = None
    value: float | None = None
    detail: tuple[tuple[str, float], ...] = ()
    if kind in (
        EventKind.COLLISION_LAYOUT,
        EventKind.COLLISION_PEDESTRIAN,
        EventKind.COLLISION_VEHICLE,
    ):
        m = _COLLISION.search(message)
        if m:
            other_id, other_class = int(m[2]), _collision_class(m[1])
    elif kind is EventKind.RED_LIGHT:
        m = _RED_LIGHT.search(message)
        other_id = int(m[1]) if m else None
    elif kind is EventKind.STOP:
        m = _STOP.search(message)
        other_id = int(m[1]) if m else None
    elif kind is EventKind.OUTSIDE_ROUTE_LANES:
        metres, value = offlane_of(message)
        detail = ((DETAIL_DISTANCE_M, metres),)
    elif kind is EventKind.MIN_SPEED:
        m = _MIN_SPEED.search(message)
        if m is None:
            raise MessageFormatError(f"cannot read the min-speed percentage from {message!r}")
        value = float(m[1])
    return Event(kind, math.nan, loc, other_id, other_class, value, detail)
