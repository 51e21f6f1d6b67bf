"""The ego car: a kinematic bicycle driven by CARLA's VehicleControl.

Control mapping (limits in :class:`harness.world.config.EgoParams`, defaults):

* ``throttle`` in [0, 1] -> ``throttle * min(3.5, 40 / v)`` m/s^2: traction limited to
  3.5 m/s^2 at low speed, then power limited (60 kW for 1.5 t: 2.0 m/s^2 at 20 m/s).
  Drag ``2.6e-4 v^2`` and rolling resistance 0.15 m/s^2 act while moving, and 0.3 m/s^2
  of engine braking with the throttle released; top speed is about 50 m/s.
* ``brake`` in [0, 1] -> ``brake * 8.0`` m/s^2 of deceleration; ``hand_brake`` brakes
  fully. Throttle and brake together add up.
* ``steer`` in [-1, 1] -> a front-wheel angle target of ``-steer * 35 deg`` (CARLA: steer
  > 0 turns RIGHT, which is clockwise, i.e. a negative yaw rate in our CCW world frame).
  The wheel follows the target at most 70 deg/s. Minimum turning radius: 2.9 m /
  tan(35 deg) = 4.1 m at the rear axle.
* Forward gear only: speed is clamped at 0, the car never reverses.

Kinematics (reference point: the box centre, half way along the wheelbase):
``beta = atan(tan(delta) / 2)``, ``x' = v cos(psi + beta)``, ``y' = v sin(psi + beta)``,
``psi' = 2 v sin(beta) / wheelbase``.

Invalid controls are rejected by :func:`harness.world.control.validate_control`
(raises :class:`~harness.world.control.InvalidControlError`), never clamped.
"""

from __future__ import annotations

import math

import numpy as np

from harness.world.config import EgoParams
from harness.world.control import VehicleControl, validate_control
from harness.world.layout import LaneIndex
from harness.world.state import EgoState


def longitudinal_accel(params: EgoParams, throttle: float, brake: float,
                       hand_brake: bool, speed: float) -> float:
    """Net longitudinal acceleration (m/s^2) for pedals at ``speed`` (m/s, >= 0).

    Not yet clamped for standstill: :meth:`EgoVehicle.apply` clamps speed at 0.
    """
    drive = throttle * min(params.max_accel, params.power_per_mass / max(speed, 1e-6))
    braking = params.max_brake_decel if hand_brake else brake * params.max_brake_decel
    resist = 0.0
    if speed > 0.0:
        resist = (params.drag_coeff * speed * speed + params.rolling_decel
                  + (1.0 - throttle) * params.engine_brake_decel)
    return drive - braking - resist


def steer_target(params: EgoParams, steer: float) -> float:
    """Front-wheel angle target (rad, CCW positive) for CARLA ``steer`` in [-1, 1]."""
    return -steer * params.max_steer_angle


class EgoVehicle:
    """The ego's state and dynamics.

    Attributes:
        x, y: box centre, m. yaw: rad (CCW from +x). speed: m/s (>= 0).
        steer_angle: front-wheel angle, rad (CCW positive).
        acceleration: last tick's longitudinal acceleration, m/s^2.
        yaw_rate: rad/s. lateral_acceleration: m/s^2 (left positive).
        id: the ego's actor id (0).
        route_merges: (lane, next lane) pairs of its route ahead, which background cars
            read at merges (world v2, :attr:`WorldConfig.ego_merges_by_route`); None
            in v1 or off its route: it may merge from any lane it is on.
    """

    id = 0

    def __init__(self, params: EgoParams, x: float, y: float, yaw: float,
                 speed: float = 0.0) -> None:
        self.params = params
        self.x, self.y, self.yaw = float(x), float(y), float(yaw)
        self.speed = max(0.0, float(speed))
        self.steer_angle = 0.0
        self.acceleration = 0.0
        self.yaw_rate = 0.0
        self.lateral_acceleration = 0.0
        self._prev = (self.x, self.y, self.yaw)
        self.route_merges: frozenset | None = None  # set by the world each tick (v2)

    def apply(self, control: VehicleControl, dt: float) -> None:
        """Validate ``control`` and integrate one tick of ``dt`` seconds.

        Raises:
            InvalidControlError: NaN, infinite or out-of-range fields.
        """
        validate_control(control)
        p = self.params
        self._prev = (self.x, self.y, self.yaw)
        target = steer_target(p, float(control.steer))
        step = p.max_steer_rate * dt
        self.steer_angle += min(max(target - self.steer_angle, -step), step)
        a = longitudinal_accel(p, float(control.throttle), float(control.brake),
                               bool(control.hand_brake), self.speed)
        v0 = self.speed
        v1 = max(0.0, v0 + a * dt)
        self.acceleration = (v1 - v0) / dt
        v = 0.5 * (v0 + v1)
        beta = math.atan(0.5 * math.tan(self.steer_angle))
        self.x += v * math.cos(self.yaw + beta) * dt
        self.y += v * math.sin(self.yaw + beta) * dt
        self.yaw_rate = 2.0 * v * math.sin(beta) / p.wheelbase
        self.yaw = _wrap(self.yaw + self.yaw_rate * dt)
        self.lateral_acceleration = v * self.yaw_rate
        self.speed = v1

    def block(self) -> None:
        """Collision response against a solid obstacle: back to the previous pose, stopped."""
        self.x, self.y, self.yaw = self._prev
        self.speed = 0.0
        self.acceleration = 0.0

    @property
    def position(self) -> np.ndarray:
        """(2,) box centre, m."""
        return np.array([self.x, self.y])

    @property
    def velocity(self) -> tuple[float, float]:
        """World velocity (vx, vy), m/s (along the heading; the slip angle is ignored)."""
        return self.speed * math.cos(self.yaw), self.speed * math.sin(self.yaw)

    def polygon(self) -> np.ndarray:
        """(4, 2) box corners, m, counter-clockwise."""
        return box_corners(self.x, self.y, self.yaw, self.params.length, self.params.width)

    def state(self, lane_index: LaneIndex | None) -> EgoState:
        """The frozen :class:`EgoState` snapshot."""
        p = self.params
        return EgoState(
            x=self.x, y=self.y, z=p.height / 2.0, yaw=self.yaw, speed=self.speed,
            acceleration=self.acceleration, yaw_rate=self.yaw_rate,
            lateral_acceleration=self.lateral_acceleration, steer_angle=self.steer_angle,
            length=p.length, width=p.width, height=p.height, lane_index=lane_index,
        )


def box_corners(x: float, y: float, yaw: float, length: float, width: float) -> np.ndarray:
    """(4, 2) corners of a box centred at (x, y) with heading ``yaw``, counter-clockwise."""
    c, s = math.cos(yaw), math.sin(yaw)
    hl, hw = 0.5 * length, 0.5 * width
    local = ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw))
    return np.array([(x + c * u - s * w, y + s * u + c * w) for u, w in local])


def _wrap(angle: float) -> float:
    """Wrap to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi
