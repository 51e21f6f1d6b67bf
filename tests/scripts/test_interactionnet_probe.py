"""scripts/interactionnet_probe.py: signed offsets from the route, against analytic answers."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "interactionnet_probe.py"
_spec = importlib.util.spec_from_file_location("interactionnet_probe", _PATH)
probe = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(probe)


def _north_route():
    """Due north (yaw +pi/2) along x = 10, 1 m spacing."""
    y = np.arange(30.0)
    return np.stack([np.full(30, 10.0), y], 1), np.full(30, math.pi / 2)


def test_signed_offset_is_positive_left_of_travel():
    pts, yaw = _north_route()
    assert probe.signed_offset(pts, yaw, (7.0, 12.0)) == pytest.approx(3.0)  # west = left
    assert probe.signed_offset(pts, yaw, (12.5, 4.0)) == pytest.approx(-2.5)
    assert probe.signed_offset(pts, yaw, (10.0, 20.0, 0.3)) == pytest.approx(0.0)


def test_add_offsets_keeps_the_plan_point_farthest_off():
    pts, yaw = _north_route()
    samples = [{"t": 1.0, "pose": [9.0, 5.0, 1.5], "plan_w": [[9.5, 6.0], [13.0, 9.0], [8.0, 9.0]]},
               {"t": 2.0, "pose": [10.0, 6.0, 1.5], "plan_w": []}]
    probe.add_offsets(samples, pts, yaw)
    assert samples[0] == {"t": 1.0, "off": 1.0, "plan_off": -3.0}
    assert samples[1]["off"] == 0.0 and samples[1]["plan_off"] is None
