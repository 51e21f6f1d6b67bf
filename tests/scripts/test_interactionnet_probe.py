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


def test_truth_is_in_the_agents_ego_frame_nearest_first():
    from harness.world.state import ActorClass

    # Ego at (10, 0) heading north; the agent's frame is x ahead, y right, yaw clockwise.
    objs = SimpleNamespace(x=np.array([13.0, 10.0, 10.0, 50.0]), y=np.array([0.0, 5.0, -2.0, 0.0]),
                           yaw=np.array([0.0, math.pi / 2, -math.pi / 2, 0.0]),
                           speed=np.array([1.0, 0.0, 2.5, 3.0]),
                           cls=np.array([ActorClass.VEHICLE, ActorClass.PARKED,
                                         ActorClass.PEDESTRIAN, ActorClass.VEHICLE]))
    rows = probe.truth_in_ego_frame(objs, (10.0, 0.0, math.pi / 2))
    assert rows == [[-2.0, 0.0, -3.1, 2.5, "pedestrian"],  # 2 m behind, facing the other way
                    [0.0, 3.0, 1.6, 1.0, "vehicle"],  # 3 m to the right, facing east: turned
                    [5.0, 0.0, 0.0, 0.0, "parked"]]  # right (clockwise); 40 m away: cut
    assert probe.truth_in_ego_frame(objs, (10.0, 0.0, math.pi / 2), k=1) == rows[:1]
    assert probe.truth_in_ego_frame(objs, (10.0, 0.0, math.pi / 2), radius=1.0) == []


def test_nearest_truth_and_the_summary_of_causes():
    from harness.world.state import ActorClass

    # Ego at the origin heading +x: ego frame x ahead, y right (= -world y).
    objs = SimpleNamespace(x=np.array([40.0, 10.0]), y=np.array([-0.4, 3.0]),
                           yaw=np.zeros(2), speed=np.array([0.0, 6.0]),
                           cls=np.array([ActorClass.VEHICLE, ActorClass.VEHICLE]))
    ego = (0.0, 0.0, 0.0)
    assert probe.nearest_truth(objs, ego, (39.5, 0.4)) == [40.0, 0.4, 0.0, 0.0, "vehicle", 0.5]
    assert probe.nearest_truth(objs, ego, (10.0, -2.0)) == [10.0, -3.0, 0.0, 6.0, "vehicle", 1.0]
    empty = SimpleNamespace(x=np.zeros(0), y=np.zeros(0), yaw=np.zeros(0), speed=np.zeros(0),
                            cls=np.zeros(0, int))
    assert probe.nearest_truth(empty, ego, (1.0, 0.0)) is None

    stop = {"stop": "collision"}
    samples = [{"t": 0.0, "stop": "none"},
               {"t": 1.0, "cause_truth": [40.0, 0.4, 0.0, 0.0, "vehicle", 0.5], **stop},
               {"t": 2.0, "cause_truth": [30.0, 0.0, 0.0, 2.0, "parked", 1.5], **stop},
               # a hit that only capped the speed (approach rule) is no stop
               {"t": 2.5, "cause_truth": [20.0, 0.0, 0.0, 0.0, "vehicle", 0.1], "stop": "none",
                "cap": 5.0},
               {"t": 3.0, "cause_truth": [12.0, 0.0, 0.0, 0.2, "vehicle", 4.0], **stop},  # far
               {"t": 4.0, "cause_truth": None, **stop}]
    assert probe.summarise_causes(samples) == (
        "collision stops 4: the cause is within 1.5 m of a true actor in 2 "
        "{'vehicle': 1, 'parked': 1}; their true speed: median 1.0 m/s, under 0.5 m/s in 1; "
        "median 35.0 m ahead (range 30.0-40.0)")
    assert probe.summarise_causes(samples[:1]) is None
    assert probe.summarise_causes(samples[2:4]).startswith("collision stops 1:")
    assert probe.summarise_causes(samples[4:]).endswith("no cause within 1.5 m of a true actor")

