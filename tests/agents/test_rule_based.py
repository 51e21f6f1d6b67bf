"""Closed-loop tests of the rule-based agent: no forecasting, current overlap only."""

import math

import numpy as np

from agents.api import Track
from agents.expert import ExpertAgent
from agents.planning import Reason
from agents.rule_based import RuleBasedAgent


def _agent(cls=RuleBasedAgent):
    a = cls()
    a.setup(None)
    return a


def _crossing_car(k):
    """A car that crosses x = 60 exactly when the lone ego gets there."""
    w = k.ScriptedWorld(k.straight())
    w.run(_agent(ExpertAgent), 20.0, until=lambda w: w.ego.x >= 60.0)
    return k.actor(2, k.ActorClass.VEHICLE, 60.0, -8.0 * w.t, math.pi / 2, 8.0)


def test_privileged_track():
    assert _agent().track is Track.PRIVILEGED


def test_does_not_brake_for_a_future_crossing_not_yet_overlapping(world_kit):
    k = world_kit
    car = _crossing_car(k)
    w = k.ScriptedWorld(k.straight(), actors=[car])
    a = _agent()
    reasons = []
    while w.t < 20.0:
        w.step(a)
        reasons.append((w.t, a.last_plan.reason, car.pose(w.t)[1]))
    # While the crossing car is out of the corridor (its nose at y < -1.6 m), the rule-based
    # agent never slows for it, although it is heading for a collision.
    early = [r for t, r, y in reasons if y < -4.0]
    assert set(early) <= {Reason.CRUISE}
    # The expert, with the same car, brakes for it before it reaches the lane.
    w2 = k.ScriptedWorld(k.straight(), actors=[_crossing_car(k)])
    e = _agent(ExpertAgent)
    early_expert = []
    while w2.t < 20.0:
        w2.step(e)
        if car.pose(w2.t)[1] < -4.0:
            early_expert.append(e.last_plan.reason)
    assert Reason.FORECAST in early_expert


def test_brakes_for_what_is_in_its_corridor_now(world_kit):
    k = world_kit
    stopped = k.actor(3, k.ActorClass.VEHICLE, 50.0, 0.0, 0.0, 0.0)
    ped = k.actor(4, k.ActorClass.PEDESTRIAN, 30.0, 0.3, math.pi / 2, 0.0, length=0.5,
                  width=0.5)
    w = k.ScriptedWorld(k.straight(), actors=[stopped])
    w.run(_agent(), 15.0)
    assert w.collisions == [] and w.ego.speed == 0.0
    w = k.ScriptedWorld(k.straight(), actors=[ped])
    w.run(_agent(), 10.0)
    assert w.collisions == [] and w.ego.speed == 0.0
    assert 30.0 - (w.ego.x + 2.45) > 2.0  # kept the pedestrian gap


def test_obeys_red_light(world_kit):
    ls = world_kit.LightState
    w = world_kit.ScriptedWorld(world_kit.straight(),
                                signals=[world_kit.Signal(1, 60.0, lambda t: ls.RED)])
    w.run(_agent(), 15.0)
    assert w.ego.speed == 0.0 and 59.0 < w.ego.x + 2.45 < 60.0
    assert np.isfinite(np.array(w.log)).all()
