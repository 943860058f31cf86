"""Wheelchair base and motor parameters (§3.2, §4: 0.89 m/s max, battery-limited).

``config.py`` puts ``DriveConfig`` in the ``Scenario`` tree as
``station.drive``. No ``from __future__ import annotations``:
``yaml_load_typed`` needs real types.
"""

from dataclasses import dataclass

# Fields that must be > 0 (masses, lengths, time constants, limits).
POSITIVE_FIELDS = ("mass", "yaw_inertia", "wheel_radius", "half_track", "motor_time_constant",
                   "max_wheel_accel", "max_wheel_force", "top_speed_full")


@dataclass
class DriveConfig:
    """Wheelchair base and motors (§3.2, §4: 0.89 m/s max, battery-limited)."""

    mass: float = 150.0
    yaw_inertia: float = 12.0
    wheel_radius: float = 0.17
    half_track: float = 0.26
    motor_time_constant: float = 0.25
    max_wheel_accel: float = 1.0
    max_wheel_force: float = 400.0
    top_speed_full: float = 0.89
    # Top speed at an empty battery, as a fraction of ``top_speed_full``.
    top_speed_empty_fraction: float = 0.7
    battery_initial: float = 1.0
    # Fraction of charge used per metre driven.
    battery_drain_per_m: float = 2.0e-4
    lateral_damping: float = 1.5e4
    rolling_resistance: float = 0.015
    wheel_slip_std: float = 0.0


def validate_drive_config(config: DriveConfig, source: str = "drive") -> None:
    """Raise ``ValueError`` naming ``source``, the key and the value of a bad setting."""
    for name in POSITIVE_FIELDS:
        if getattr(config, name) <= 0:
            raise ValueError(f"{source}.{name} = {getattr(config, name)!r}: must be > 0")
    if not 0 <= config.battery_initial <= 1:
        raise ValueError(f"{source}.battery_initial = {config.battery_initial!r}: "
                         "must be in [0, 1]")
