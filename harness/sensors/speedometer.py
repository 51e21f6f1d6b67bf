"""Speedometer: ``{'speed': float}`` forward speed in m/s, as the leaderboard's
``SpeedometerReader`` (velocity projected on the vehicle's forward axis)."""

from __future__ import annotations

from harness.world.state import EgoState


def read_speed(ego: EgoState) -> dict[str, float]:
    """The ego's forward speed, m/s (never negative: the ego has no reverse gear)."""
    return {"speed": float(ego.speed)}
