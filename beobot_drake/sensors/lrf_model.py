"""Hokuyo UTM-30LX class laser range finder model (§3.2.2, §4).

The paper's LRF scans 270 degrees in 0.25 degree steps (1081 beams) out to
30 m at 20 Hz, 0.60 m above the ground. Beam ``i`` points at
``angle_min + i * angle_increment`` in the sensor frame, REP-103: ``angle_min
= -fov/2`` is the rightmost beam and angles increase counter-clockwise.

Readings follow REP-117: ``+inf`` when nothing is hit within ``range_max``
(the ray is free as far as the sensor sees), ``-inf`` for a measured range
below ``range_min`` (the scanner's too-close error code: something is there
but cannot be placed), and NaN for a random dropout (glass, black cloth,
grazing incidence: nothing can be concluded). The Gaussian range
noise is applied before the validity checks, so a target right at a limit
reads valid or invalid at random, as on the real device.
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.sensors.raycast import cast_rays
from beobot_drake.sensors.sensor_config import LrfConfig, validate_lrf_config


class LrfModel:
    """Scan geometry and noise of the station LRF, built from ``LrfConfig``."""

    def __init__(self, config: LrfConfig) -> None:
        validate_lrf_config(config)
        self.config = config
        fov = math.radians(config.fov_deg)
        self.angle_min = -0.5 * fov
        self.angle_increment = fov / (config.num_beams - 1)
        self.beam_angles = self.angle_min + self.angle_increment * np.arange(config.num_beams)

    def true_ranges(self, origin_xy: np.ndarray, yaw: float, boxes: np.ndarray,
                    circles: np.ndarray) -> np.ndarray:
        """Noise-free ranges (inf where nothing within ``range_max``) from the sensor pose."""
        return cast_rays(origin_xy, self.beam_angles + yaw, boxes, circles,
                         self.config.range_max)

    def scan(self, origin_xy: np.ndarray, yaw: float, boxes: np.ndarray, circles: np.ndarray,
             rng: np.random.Generator) -> np.ndarray:
        """One noisy scan: (num_beams,) ranges in metres, REP-117 codes for invalid beams.

        ``origin_xy``/``yaw`` are the sensor's world pose; ``boxes`` (M, 5) and
        ``circles`` (K, 3) the footprints at scan height (see ``raycast``).
        Draws exactly ``2 * num_beams`` samples from ``rng`` per scan.
        """
        cfg = self.config
        n = cfg.num_beams
        ranges = self.true_ranges(origin_xy, yaw, boxes, circles)
        noise = rng.normal(0.0, 1.0, n) * cfg.range_noise_std
        dropped = rng.random(n) < cfg.dropout_prob
        measured = ranges + noise                      # inf stays inf
        measured[measured > cfg.range_max] = np.inf
        measured[measured < cfg.range_min] = -np.inf
        measured[dropped] = np.nan
        return measured
