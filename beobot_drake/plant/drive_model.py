"""Wheelchair base drive model (DESIGN.md "Plant and sensors", §3.2, §4).

Pure Python, no Drake. The chain is

    (v, omega) command -> wheel surface-speed targets, scaled to the
    battery-limited top speed (§4: 0.89 m/s maximum, 0.66 m/s average "caused
    by a dropping battery charge") -> first-order motor lag with an
    acceleration limit -> per-wheel traction force (stiff speed loop with
    rolling-resistance feedforward, limited by ``max_wheel_force``) -> body forces with
    stiff lateral no-slip damping and smooth rolling resistance -> world-frame
    generalized forces [fx, fy, tau_z] for a PlanarJoint whose child frame sits
    at the middle of the drive axle.

Scalars use ``math``, not numpy arrays, and the constants are precomputed:
``DriveModel`` runs several hundred times per simulated second inside the
integrator, and its cost sets the plant's real-time factor.
"""

from __future__ import annotations

import math

from beobot_drake.plant.drive_config import DriveConfig

GRAVITY = 9.81
# The wheel speed loop pulls the ground speed of each wheel onto its lagged
# target with this time constant. 20 ms is much faster than the 0.25 s motor
# lag, so the body follows the lag; 2k/m = 1/0.02 = 50 1/s keeps h*lambda = 0.5
# at the 0.01 s max step (RK3 is stable up to about 2.5).
WHEEL_SPEED_TRACKING_TIME = 0.02
# Rolling resistance is c_rr m g tanh(u / this): smooth through zero speed so
# the integrator never sees a sign jump, and within 1% of c_rr m g above 5 cm/s.
ROLLING_SMOOTHING_SPEED = 0.02


def wheel_speeds(v: float, omega: float, half_track: float) -> tuple[float, float]:
    """Differential-drive kinematics: (left, right) wheel surface speeds, m/s."""
    return v - omega * half_track, v + omega * half_track


def top_speed(config: DriveConfig, battery: float) -> float:
    """Top wheel speed at a battery charge in [0, 1] (§4: the speed drops with charge).

    Linear from ``top_speed_full * top_speed_empty_fraction`` (empty) to
    ``top_speed_full`` (full); the defaults give 0.89 m/s falling to 0.62 m/s,
    bracketing the paper's 0.66 m/s average.
    """
    charge = min(max(battery, 0.0), 1.0)
    frac = config.top_speed_empty_fraction
    return config.top_speed_full * (frac + (1.0 - frac) * charge)


def stable_max_step(config: DriveConfig) -> float:
    """Largest integrator step for the explicit lateral damper: m / C."""
    return config.mass / config.lateral_damping


def check_step(config: DriveConfig, max_step: float) -> None:
    """Raise ``ValueError`` if ``max_step`` exceeds m / C (explicit stiff damping)."""
    if config.lateral_damping <= 0:
        raise ValueError(
            f"station.drive.lateral_damping = {config.lateral_damping!r}: must be > 0"
        )
    limit = stable_max_step(config)
    if max_step > limit * (1.0 + 1e-9):
        raise ValueError(
            f"sim.simulator.max_step_size = {max_step!r}: exceeds station.drive.mass / "
            f"station.drive.lateral_damping = {limit:.4g} s; the explicit lateral "
            "no-slip damper would be unstable"
        )


class DriveModel:
    """The drive of one wheelchair, with the constants of ``config`` precomputed.

    Wheel order is always (left, right); "lagged" are the motor-lagged wheel
    speed targets, "ground" the actual ground speeds under the wheels.
    """

    def __init__(self, config: DriveConfig):
        self.config = config
        self._b = config.half_track
        self._tau = config.motor_time_constant
        self._accel = config.max_wheel_accel
        self._gain = config.mass / (2.0 * WHEEL_SPEED_TRACKING_TIME)
        self._rolling = config.rolling_resistance * 0.5 * config.mass * GRAVITY
        self._force_limit = config.max_wheel_force
        self._lateral = config.lateral_damping
        self._drain = config.battery_drain_per_m

    def wheel_targets(self, v: float, omega: float, battery: float) -> tuple[float, float]:
        """Wheel speed targets for (v, omega), scaled so neither exceeds the top speed.

        Both wheels scale by the same factor, which keeps the turn radius v / omega.
        """
        left, right = wheel_speeds(v, omega, self._b)
        peak = max(abs(left), abs(right))
        limit = top_speed(self.config, battery)
        if peak > limit:
            return left * limit / peak, right * limit / peak
        return left, right

    def lag_rates(
        self, v: float, omega: float, lagged_l: float, lagged_r: float, battery: float
    ) -> tuple[float, float]:
        """d(lagged)/dt per wheel: first-order lag toward the target, clipped to ±max accel."""
        target_l, target_r = self.wheel_targets(v, omega, battery)
        a = self._accel
        rate_l = (target_l - lagged_l) / self._tau
        rate_r = (target_r - lagged_r) / self._tau
        return min(max(rate_l, -a), a), min(max(rate_r, -a), a)

    def wheel_forces(
        self, lagged_l: float, lagged_r: float, ground_l: float, ground_r: float
    ) -> tuple[float, float]:
        """Traction of each wheel (N), limited to ±``max_wheel_force``.

        The motor controller's stiff speed loop (``WHEEL_SPEED_TRACKING_TIME``)
        pulls each wheel's ground speed onto its lagged target, and it feeds
        forward the rolling resistance at the target speed, so the wheels hold
        the target at steady state.
        """
        s = ROLLING_SMOOTHING_SPEED
        f_l = self._rolling * math.tanh(lagged_l / s) + self._gain * (lagged_l - ground_l)
        f_r = self._rolling * math.tanh(lagged_r / s) + self._gain * (lagged_r - ground_r)
        lim = self._force_limit
        return min(max(f_l, -lim), lim), min(max(f_r, -lim), lim)

    def body_forces(
        self, lagged_l: float, lagged_r: float, v_forward: float, v_lateral: float,
        yaw_rate: float,
    ) -> tuple[float, float, float]:
        """Body-frame (f_forward, f_lateral, tau_z) at the drive axle centre.

        Traction and rolling resistance act at each wheel (half the weight on
        each); the lateral no-slip constraint is the explicit damper
        ``-lateral_damping * v_lateral``.
        """
        ground_l, ground_r = wheel_speeds(v_forward, yaw_rate, self._b)
        f_l, f_r = self.wheel_forces(lagged_l, lagged_r, ground_l, ground_r)
        s = ROLLING_SMOOTHING_SPEED
        f_l -= self._rolling * math.tanh(ground_l / s)
        f_r -= self._rolling * math.tanh(ground_r / s)
        return f_l + f_r, -self._lateral * v_lateral, self._b * (f_r - f_l)

    def generalized_force(
        self, lagged_l: float, lagged_r: float, yaw: float, vx: float, vy: float, wz: float
    ) -> tuple[float, float, float]:
        """PlanarJoint generalized force [fx, fy, tau_z] (world frame) from world velocities."""
        c, s = math.cos(yaw), math.sin(yaw)
        f_fwd, f_lat, tau = self.body_forces(
            lagged_l, lagged_r, c * vx + s * vy, -s * vx + c * vy, wz)
        return c * f_fwd - s * f_lat, s * f_fwd + c * f_lat, tau

    def ground_speeds(self, yaw: float, vx: float, vy: float, wz: float) -> tuple[float, float]:
        """Actual (left, right) wheel ground speeds from world-frame velocities."""
        return wheel_speeds(math.cos(yaw) * vx + math.sin(yaw) * vy, wz, self._b)

    def battery_rate(self, ground_l: float, ground_r: float, battery: float) -> float:
        """d(charge)/dt: drains per metre of wheel travel (mean of both wheels).

        Wheel travel rather than body travel, so turning in place drains too.
        """
        if battery <= 0.0:
            return 0.0
        return -self._drain * 0.5 * (abs(ground_l) + abs(ground_r))
