"""Compass + gyro + accelerometer model (§3, MicroStrain 3DM-GX2 class IMU).

The paper's IMU has a compass giving the absolute heading that road
recognition (§3.2.1) and the odometry filter (§3.1) use, plus a gyro. Each
channel is truth plus a constant bias plus white Gaussian noise, with the
biases and standard deviations of ``ImuConfig``. The optional magnetic
disturbance near ferrous objects (§3) is not modelled.

The accelerometer reports specific force in the body frame (REP-145: +g on z
at rest): ``R(yaw)^T a_world + (0, 0, g)``.
"""

from __future__ import annotations

import numpy as np

from beobot_drake.messages import ImuReading
from beobot_drake.sensors.sensor_config import ImuConfig

GRAVITY = 9.80665


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle to (-pi, pi]."""
    return np.pi - np.mod(np.pi - a, 2.0 * np.pi)


def body_accel(v_prev_world: np.ndarray, v_world: np.ndarray, yaw: float,
               dt: float) -> np.ndarray:
    """Planar body-frame acceleration (2,) from two world-frame velocities ``dt`` apart."""
    if dt <= 0.0:
        raise ValueError(f"body_accel: dt must be > 0, got {dt!r}")
    a = (np.asarray(v_world, dtype=float) - np.asarray(v_prev_world, dtype=float)) / dt
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * a[0] + s * a[1], c * a[1] - s * a[0]])


class ImuModel:
    """Biased, noisy compass heading, gyro yaw rate and accelerometer from ``ImuConfig``."""

    def __init__(self, config: ImuConfig) -> None:
        for name in ("heading_noise_std", "gyro_noise_std", "accel_noise_std"):
            value = getattr(config, name)
            if not value >= 0.0:
                raise ValueError(f"scenario station.imu.{name}: must be >= 0, got {value!r}")
        self.config = config

    def measure(self, stamp: float, yaw: float, yaw_rate: float, accel_body_xy: np.ndarray,
                rng: np.random.Generator) -> ImuReading:
        """Sample the IMU at true ``yaw`` (rad), ``yaw_rate`` (rad/s), planar body accel.

        The heading is wrapped to (-pi, pi]. Draws exactly 5 standard normals
        from ``rng`` per call.
        """
        cfg = self.config
        z = rng.normal(0.0, 1.0, 5)
        heading = wrap_angle(yaw + cfg.heading_bias + cfg.heading_noise_std * z[0])
        rate = yaw_rate + cfg.gyro_bias + cfg.gyro_noise_std * z[1]
        ax, ay = np.asarray(accel_body_xy, dtype=float).reshape(2)
        accel = (float(ax + cfg.accel_noise_std * z[2]),
                 float(ay + cfg.accel_noise_std * z[3]),
                 float(GRAVITY + cfg.accel_noise_std * z[4]))
        return ImuReading(stamp, float(heading), float(rate), accel)
