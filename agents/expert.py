"""The privileged expert: a rule-based autopilot in the spirit of the CARLA /
TransFuser autopilot used for data collection (agents spec A3.4).

It follows the dense route with a windowed-PID lateral controller towards an
aim point ahead (further at speed) and a PID longitudinal controller towards
the target speed of :class:`agents.planning.Planner`: the lane's speed limit,
the curvature-limited speed, stops at red/yellow lights and stop signs,
following and yielding (pedestrians, vehicles) in the route corridor, and
braking on the predicted overlap of its own rollout along the route with the
kinematic-bicycle forecasts of the actors around it. It detours around static
obstacles in its lane onto a free neighbouring lane. It never reverses.

Settings: :data:`agents.planning.EXPERT` and :data:`EXPERT_CONTROL`; an
``--agent-config`` JSON file may override fields of both::

    {"planner": {"max_speed": 8.0}, "lateral": {"damping": 0.9}}
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

from agents.api import AutonomousAgent, Track, VehicleControl
from agents.controllers import (
    AUTOPILOT_SPEED,
    LateralConfig,
    LateralController,
    LongitudinalConfig,
    LongitudinalController,
    PIDGains,
)
from agents.planning import EXPERT, Plan, Planner, PlannerConfig
from agents.scene import scene_from_view


@dataclasses.dataclass(frozen=True)
class ControlConfig:
    """The controllers of a privileged planner agent.

    Attributes:
        lateral: steering PID towards the aim point.
        longitudinal: speed PID with a proportional brake.
    """

    lateral: LateralConfig
    longitudinal: LongitudinalConfig


EXPERT_CONTROL = ControlConfig(
    # The TransFuser autopilot's turn gains (agents spec A5: 1.25 / 0.75 / 0.3)
    # re-tuned for this car's 35 deg wheel lock (CARLA's cars have about 70, so
    # the same aim angle needs about twice the steer): tuned in closed loop with
    # harness.world.ego on 6-60 m radius curves and 1.5 m offsets (< 0.4 m
    # error, no overshoot; see tests/agents/test_expert.py).
    lateral=LateralConfig(gains=PIDGains(2.0, 0.5, 0.3, 20)),
    # The autopilot's speed PID; brakes proportionally (1 pedal per m/s of
    # over-speed: 8 m/s^2 per m/s with this car's brake).
    longitudinal=LongitudinalConfig(gains=AUTOPILOT_SPEED, brake_gain=1.0, brake_ratio=1.02,
                                    min_brake=0.05),
)
"""Controller settings of the expert and the rule-based agent."""


class PlannerAgent(AutonomousAgent):
    """A privileged agent driven by :class:`Planner` and the PID controllers.

    Attributes:
        planner_config: the planner preset (class attribute; override per subclass).
        control_config: the controllers (class attribute).
        last_plan: the most recent :class:`Plan` (for debugging and tests).
    """

    planner_config: PlannerConfig = EXPERT
    control_config: ControlConfig = EXPERT_CONTROL

    def setup(self, path_to_conf_file: str | None) -> None:
        """Take the privileged track; read optional JSON overrides."""
        self.track = Track.PRIVILEGED
        planner, control = self.planner_config, self.control_config
        if path_to_conf_file:
            with open(path_to_conf_file, encoding="utf-8") as f:
                overrides: dict[str, Any] = json.load(f)
            planner = dataclasses.replace(planner, **overrides.get("planner", {}))
            lat = dataclasses.replace(control.lateral, **overrides.get("lateral", {}))
            lon = dataclasses.replace(control.longitudinal, **overrides.get("longitudinal", {}))
            control = ControlConfig(lat, lon)
        self.planner = Planner(planner)
        self.lateral = LateralController(control.lateral)
        self.longitudinal = LongitudinalController(control.longitudinal)
        self._route_key: int | None = None
        self._maps: dict[str, Any] = {}
        self.last_plan: Plan | None = None

    def sensors(self) -> list[dict]:
        """No sensors: the privileged view is all this agent reads."""
        return []

    def run_step(self, input_data: dict[str, tuple[int, Any]], timestamp: float
                 ) -> VehicleControl:
        """Plan on ``input_data["privileged"]`` and return the PID control."""
        if not hasattr(self, "planner"):
            self.setup(None)
        _, view = input_data["privileged"]
        if self._route_key != id(view.route):
            self.planner.reset(view.route)
            self.lateral.reset()
            self.longitudinal.reset()
            self._route_key = id(view.route)
        scene = scene_from_view(view, timestamp, self._town_map(view))
        plan = self.planner.plan(scene)
        self.last_plan = plan
        ego = scene.ego
        steer = self.lateral.step(np.array([ego.x, ego.y]), ego.yaw, ego.speed, plan.aim)
        throttle, brake = self.longitudinal.step(plan.target_speed, ego.speed)
        if plan.target_speed < 0.05 and ego.speed < 0.5:
            steer = 0.0
        return VehicleControl(throttle=throttle, steer=_finite(steer), brake=brake)

    town_map: Any = None
    """A town map to use instead of looking up ``view.town`` (tests, tools)."""

    def _town_map(self, view) -> Any:
        """The static town map (privileged agents know the map, as CARLA's
        ``Track.MAP``), or None when the view does not name its town."""
        if self.town_map is not None:
            return self.town_map
        town = getattr(view, "town", None)
        if town is None:
            return None
        if town not in self._maps:
            from harness.world.towns import get_town

            self._maps[town] = get_town(town)
        return self._maps[town]


class ExpertAgent(PlannerAgent):
    """The privileged expert (registered as ``expert``)."""

    planner_config = EXPERT


def _finite(x: float) -> float:
    return float(x) if math.isfinite(x) else 0.0
