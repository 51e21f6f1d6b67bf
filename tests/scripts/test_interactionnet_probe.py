"""scripts/interactionnet_probe.py: signed offsets from the route, against analytic answers."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from agents.route_geometry import RouteGeometry

_PATH = Path(__file__).resolve().parents[2] / "scripts" / "interactionnet_probe.py"
_spec = importlib.util.spec_from_file_location("interactionnet_probe", _PATH)
probe = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(probe)


def _north_route():
    """Due north (yaw +pi/2) along x = 10, 1 m spacing."""
    y = np.arange(30.0)
    dense = SimpleNamespace(points=np.stack([np.full(30, 10.0), y], 1),
                            yaw=np.full(30, math.pi / 2), commands=np.full(30, 4))
    return RouteGeometry.from_dense(dense)


def test_offsets_are_positive_left_of_travel():
    route = _north_route()
    samples = [{"t": 0.0, "pose": [7.0, 12.0, 0.0], "plan_w": [[12.5, 4.0]]},
               {"t": 0.5, "pose": [10.0, 20.0, 0.3], "plan_w": [[10.0, 3.0]]}]
    probe.add_offsets(samples, route)
    assert samples[0]["off"] == pytest.approx(3.0)  # west = left
    assert samples[0]["plan_off"] == pytest.approx(-2.5)
    assert samples[1]["off"] == pytest.approx(0.0) and samples[1]["plan_off"] == 0.0


def test_add_offsets_keeps_the_plan_point_farthest_off():
    route = _north_route()
    samples = [{"t": 1.0, "pose": [9.0, 5.0, 1.5], "plan_w": [[9.5, 6.0], [13.0, 9.0], [8.0, 9.0]]},
               {"t": 2.0, "pose": [10.0, 6.0, 1.5], "plan_w": []}]
    probe.add_offsets(samples, route)
    assert samples[0] == {"t": 1.0, "off": 1.0, "plan_off": -3.0}
    assert samples[1]["off"] == 0.0 and samples[1]["plan_off"] is None
