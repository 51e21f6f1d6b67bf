"""PID controllers shared by the privileged expert and rule-based agents.

All the reference agents (agents spec A5) use the same *windowed* PID: the
integral term is the mean of the last ``n`` errors and the derivative is the
last difference of errors (not divided by dt, as in TransFuser's
``team_code_transfuser/model.py`` and LAV). The lateral error is the angle to
an aim point in degrees divided by 90; the longitudinal error is the speed
error in m/s, clipped to ``[0, clip_delta]``.

Sign convention (CARLA): in the ego frame x points forward and y to the
*right*, and ``steer > 0`` steers right. The world frame is right-handed with
yaw counter-clockwise, so a point to the ego's right has a *negative* lateral
coordinate in the world-aligned left-positive frame; :func:`aim_angle` does that
flip.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PIDGains:
    """Gains of a windowed PID.

    Attributes:
        kp: proportional gain.
        ki: gain on the mean of the last ``n`` errors.
        kd: gain on the last error difference.
        n: window length (ticks).
    """

    kp: float
    ki: float
    kd: float
    n: int = 20

    def __post_init__(self) -> None:
        if self.n < 1:
            raise ValueError(f"PIDGains.n must be >= 1, got {self.n}")


# Presets (agents spec A5 / A3.2 / A3.4; sources: TransFuser 2022 config.py,
# team_code_autopilot/autopilot.py, LAV v2 config, PlanT model.py).
TRANSFUSER_TURN = PIDGains(1.25, 0.75, 0.3, 20)
"""TransFuser 2022 lateral PID."""
TRANSFUSER_SPEED = PIDGains(5.0, 0.5, 1.0, 20)
"""TransFuser 2022 longitudinal PID."""
AUTOPILOT_TURN = PIDGains(1.25, 0.75, 0.3, 40)
"""TransFuser autopilot (expert) lateral PID."""
AUTOPILOT_SPEED = PIDGains(5.0, 0.5, 1.0, 40)
"""TransFuser autopilot (expert) longitudinal PID."""
LAV_TURN = PIDGains(0.8, 0.5, 0.2, 40)
"""LAV v2 lateral PID."""
LAV_SPEED = PIDGains(5.0, 0.5, 1.0, 40)
"""LAV v2 longitudinal PID."""
PLANT_TURN = PIDGains(0.9, 0.75, 0.3, 20)
"""PlanT lateral PID."""


class PIDController:
    """Windowed PID: ``kp*e + ki*mean(last n e) + kd*(e - e_prev)``."""

    def __init__(self, gains: PIDGains) -> None:
        self.gains = gains
        self._window: deque[float] = deque([0.0] * gains.n, maxlen=gains.n)

    def reset(self) -> None:
        """Forget the error history."""
        self._window = deque([0.0] * self.gains.n, maxlen=self.gains.n)

    def step(self, error: float) -> float:
        """Push ``error`` and return the control output."""
        self._window.append(float(error))
        integral = sum(self._window) / len(self._window)
        derivative = self._window[-1] - self._window[-2] if len(self._window) >= 2 else 0.0
        g = self.gains
        return g.kp * error + g.ki * integral + g.kd * derivative


def aim_angle(ego_xy: np.ndarray, ego_yaw: float, aim_xy: np.ndarray) -> float:
    """Angle from the ego heading to ``aim_xy``, rad, **positive to the right**.

    ``ego_xy`` and ``aim_xy`` are (2,) world points; ``ego_yaw`` is CCW rad.
    """
    dx = float(aim_xy[0] - ego_xy[0])
    dy = float(aim_xy[1] - ego_xy[1])
    c, s = math.cos(ego_yaw), math.sin(ego_yaw)
    forward = c * dx + s * dy
    left = -s * dx + c * dy
    return math.atan2(-left, forward)


@dataclass(frozen=True)
class LateralConfig:
    """Lateral (steering) controller.

    Attributes:
        gains: the windowed PID on ``angle_deg / 90``.
        damping: output multiplier (TransFuser ``steer_damping``-style), 1 = none.
        min_speed: below this speed (m/s) the error is forced to 0, as in
            TransFuser (``angle = 0 when v < 0.01``).
    """

    gains: PIDGains = AUTOPILOT_TURN
    damping: float = 1.0
    min_speed: float = 0.01


class LateralController:
    """Steer towards an aim point: ``steer = clip(PID(angle_deg / 90), -1, 1)``."""

    def __init__(self, config: LateralConfig = LateralConfig()) -> None:
        self.config = config
        self.pid = PIDController(config.gains)

    def reset(self) -> None:
        """Forget the error history."""
        self.pid.reset()

    def step(self, ego_xy: np.ndarray, ego_yaw: float, speed: float, aim_xy: np.ndarray) -> float:
        """Return the CARLA steer in [-1, 1] (> 0 right) towards ``aim_xy``."""
        angle = aim_angle(ego_xy, ego_yaw, aim_xy)
        if speed < self.config.min_speed:
            angle = 0.0
        out = self.pid.step(math.degrees(angle) / 90.0) * self.config.damping
        return _clip(out, -1.0, 1.0)


@dataclass(frozen=True)
class LongitudinalConfig:
    """Speed controller (TransFuser's rules, agents spec A3.2), plus an optional
    proportional brake for smooth stops.

    Attributes:
        gains: windowed PID on ``clip(target - v, 0, clip_delta)``.
        clip_delta: the speed error is clipped to ``[0, clip_delta]`` m/s.
        max_throttle: throttle cap.
        brake_speed: a target below this (m/s) means "stop": full brake.
        brake_ratio: brake when ``v / target`` exceeds this.
        brake_gain: brake pedal per m/s of over-speed when braking for
            over-speed; ``None`` gives TransFuser's binary full brake.
        min_brake: the smallest brake pedal applied when braking with
            ``brake_gain`` set.
    """

    gains: PIDGains = AUTOPILOT_SPEED
    clip_delta: float = 0.25
    max_throttle: float = 0.75
    brake_speed: float = 0.4
    brake_ratio: float = 1.1
    brake_gain: float | None = None
    min_brake: float = 0.1


class LongitudinalController:
    """Track a target speed with throttle and brake; never asks for reverse."""

    def __init__(self, config: LongitudinalConfig = LongitudinalConfig()) -> None:
        self.config = config
        self.pid = PIDController(config.gains)

    def reset(self) -> None:
        """Forget the error history."""
        self.pid.reset()

    def step(self, target_speed: float, speed: float) -> tuple[float, float]:
        """Return ``(throttle, brake)``, each in [0, 1], for the target (m/s)."""
        c = self.config
        target = max(0.0, float(target_speed))
        if target < c.brake_speed:
            self.pid.reset()
            return 0.0, 1.0
        if speed > target * c.brake_ratio:
            self.pid.reset()
            if c.brake_gain is None:
                return 0.0, 1.0
            brake = _clip(c.brake_gain * (speed - target), c.min_brake, 1.0)
            return 0.0, brake
        delta = _clip(target - speed, 0.0, c.clip_delta)
        throttle = _clip(self.pid.step(delta), 0.0, c.max_throttle)
        return throttle, 0.0


def _clip(x: float, lo: float, hi: float) -> float:
    """Scalar clip (numpy's is slow on Python floats)."""
    return float(min(max(x, lo), hi))
