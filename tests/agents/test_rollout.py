"""Tests of agents/rollout.py."""

import numpy as np

from agents.rollout import speed_rollout


def test_speed_rollout_analytic():
    s = speed_rollout(2.0, 6.0, 2.0, 3.0, 0.5, 8)
    t = 0.5 * np.arange(1, 9)
    # accelerate for 2 s (s = 2t + t^2), then 6 m/s
    want = np.where(t <= 2.0, 2 * t + t**2, 8.0 + 6.0 * (t - 2.0))
    np.testing.assert_allclose(s, want)
    s = speed_rollout(6.0, 0.0, 2.0, 3.0, 1.0, 4)  # stops after 2 s at 6 m
    np.testing.assert_allclose(s, [4.5, 6.0, 6.0, 6.0])
