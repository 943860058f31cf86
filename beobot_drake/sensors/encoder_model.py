"""Quadrature wheel encoder model: cumulative rotation to cumulative ticks (§3.1).

The paper's encoders count at 80 kHz; the station does not simulate each
edge. It integrates wheel rotation (the drive system's cumulative wheel
angles) and quantizes it, which is what the odometry filter sees when it reads
the counters (DESIGN.md "Station and brain ports").

``EncoderConfig.scale_error_std`` is modelled as a per-wheel scale error drawn once
per run: the wheel's true rolling distance per revolution differs from the
nominal ``2 pi r`` the odometry assumes (tyre compression, steady slip on
grass or paving). Time-varying slip belongs to the drive
(``DriveConfig.wheel_slip_std``), since it changes how the wheel turns, not
how the encoder counts.
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.sensors.sensor_config import EncoderConfig


def angle_to_ticks(angle_rad: float, ticks_per_rev: int) -> int:
    """Cumulative ticks for a cumulative rotation (floor quantization, negative backwards)."""
    return int(math.floor(angle_rad * ticks_per_rev / (2.0 * math.pi)))


def ticks_to_distance(ticks: int, ticks_per_rev: int, wheel_radius: float) -> float:
    """Rolling distance (m) of ``ticks`` counts on a wheel of ``wheel_radius`` (m)."""
    return 2.0 * math.pi * wheel_radius * ticks / ticks_per_rev


class EncoderModel:
    """Left/right encoders with quantization and a constant per-wheel scale error."""

    def __init__(self, config: EncoderConfig, rng: np.random.Generator) -> None:
        if not (isinstance(config.ticks_per_rev, int) and config.ticks_per_rev > 0):
            raise ValueError("scenario station.encoders.ticks_per_rev: must be a positive "
                             f"integer, got {config.ticks_per_rev!r}")
        if not config.scale_error_std >= 0.0:
            raise ValueError(f"scenario station.encoders.scale_error_std: must be >= 0, "
                             f"got {config.scale_error_std!r}")
        self.ticks_per_rev = config.ticks_per_rev
        self.scale = tuple(float(s) for s in 1.0 + config.scale_error_std * rng.normal(0.0, 1.0, 2))

    def ticks(self, left_angle: float, right_angle: float) -> tuple[int, int]:
        """Cumulative (left, right) ticks for cumulative wheel angles (rad)."""
        return (angle_to_ticks(left_angle * self.scale[0], self.ticks_per_rev),
                angle_to_ticks(right_angle * self.scale[1], self.ticks_per_rev))
