"""The ego's longitudinal rollout used by the planner's forecasts and detours."""

from __future__ import annotations

import numpy as np


def speed_rollout(v0: float, v_target: float, accel: float, decel: float, dt: float,
                  steps: int) -> np.ndarray:
    """Distance travelled, (steps,) m at ``dt, 2 dt, ...``, when the speed moves
    from ``v0`` to ``v_target`` at ``accel`` (speeding up) or ``decel`` (slowing
    down), then holds."""
    t = dt * np.arange(1, steps + 1)
    rate = accel if v_target >= v0 else -decel
    t_ch = abs(v_target - v0) / max(abs(rate), 1e-9)
    tc = np.minimum(t, t_ch)
    return v0 * tc + 0.5 * rate * tc**2 + v_target * (t - tc)
