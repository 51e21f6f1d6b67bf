"""VehicleControl: the ego's command, in CARLA's shape.

``throttle`` in [0, 1], ``steer`` in [-1, 1], ``brake`` in [0, 1]. The ego has
no reverse gear. Invalid values are rejected by :func:`validate_control`, never
clamped silently.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


class InvalidControlError(ValueError):
    """A control with a NaN, an infinity or an out-of-range value."""


@dataclass(frozen=True)
class VehicleControl:
    """CARLA ``carla.VehicleControl`` (the fields the benchmark uses).

    Attributes:
        throttle: pedal, 0 to 1.
        steer: -1 (full left) to 1 (full right), CARLA's sign convention.
        brake: pedal, 0 to 1.
        hand_brake: locks the wheels (full braking).
    """

    throttle: float = 0.0
    steer: float = 0.0
    brake: float = 0.0
    hand_brake: bool = False


_RANGES = {"throttle": (0.0, 1.0), "steer": (-1.0, 1.0), "brake": (0.0, 1.0)}


def validate_control(control: VehicleControl) -> VehicleControl:
    """Return ``control`` if valid, else raise :class:`InvalidControlError`.

    The message names the bad field and value, e.g. ``steer=nan``.
    """
    if not isinstance(control, VehicleControl):
        raise InvalidControlError(
            f"control must be a VehicleControl, got {type(control).__name__}"
        )
    for name, (lo, hi) in _RANGES.items():
        value = getattr(control, name)
        try:
            x = float(value)
        except (TypeError, ValueError):
            raise InvalidControlError(f"{name}={value!r} is not a number") from None
        if not math.isfinite(x):
            raise InvalidControlError(f"{name}={x} is not finite")
        if not lo <= x <= hi:
            raise InvalidControlError(f"{name}={x} is outside [{lo}, {hi}]")
    return control
