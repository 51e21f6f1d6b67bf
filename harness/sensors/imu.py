"""IMU: accelerometer, gyroscope and compass as CARLA's ``sensor.other.imu``.

Data (7,) float64, as the leaderboard hands it to agents:
``[acc_x, acc_y, acc_z, gyro_x, gyro_y, gyro_z, compass]``.

* Accelerometer, m/s^2, sensor frame (x forward, y right, z up): the ego's
  longitudinal and lateral acceleration plus the reaction to gravity
  (+9.81 on z at rest, as CARLA). A left turn (CCW, our positive lateral
  acceleration) reads negative y.
* Gyroscope, rad/s, sensor frame: CARLA's frame is left-handed, so a
  counter-clockwise (left) yaw rate reads negative z.
* Compass, rad in [0, 2 pi): 0 facing north (world +y), pi/2 facing east
  (world +x), clockwise (CARLA: ``compass = yaw_carla + pi/2``).

The values are those of the ego's reference point rotated into the sensor's
orientation (the lever-arm terms of an off-centre mounting are ignored).
"""

from __future__ import annotations

import math

import numpy as np

from harness.sensors.projection import carla_rotation
from harness.sensors.specs import ImuParams, SensorSpec
from harness.world.state import EgoState

GRAVITY = 9.81
"""m/s^2 (CARLA's IMU uses 9.81)."""


def compass(world_yaw: float) -> float:
    """Compass reading (rad, clockwise from north) of a world heading (rad, CCW from +x)."""
    return (math.pi / 2.0 - world_yaw) % (2.0 * math.pi)


def read_imu(spec: SensorSpec, ego: EgoState, rng: np.random.Generator | None = None) -> np.ndarray:
    """(7,) float64 IMU reading of a sensor mounted on the ego."""
    r_ego_sensor = carla_rotation(spec.roll, spec.pitch, spec.yaw)
    acc_ego = np.array([ego.acceleration, -ego.lateral_acceleration, GRAVITY])
    gyro_ego = np.array([0.0, 0.0, -ego.yaw_rate])
    acc = r_ego_sensor.T @ acc_ego
    gyro = r_ego_sensor.T @ gyro_ego
    p = spec.imu or ImuParams()
    gyro += (p.noise_gyro_bias_x, p.noise_gyro_bias_y, p.noise_gyro_bias_z)
    if rng is not None:
        acc += rng.normal(0.0, 1.0, 3) * (p.noise_accel_stddev_x, p.noise_accel_stddev_y,
                                          p.noise_accel_stddev_z)
        gyro += rng.normal(0.0, 1.0, 3) * (p.noise_gyro_stddev_x, p.noise_gyro_stddev_y,
                                           p.noise_gyro_stddev_z)
    heading = ego.yaw - math.radians(spec.yaw)
    return np.concatenate([acc, gyro, [compass(heading)]])
