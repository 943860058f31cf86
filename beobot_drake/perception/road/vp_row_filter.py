"""The VP row estimated from the road lines over time (``road.geometry.vp_row: estimate``).

Not the paper's: §3.2.1 puts the VP on the manually calibrated horizon, the
right model for a camera rigidly fixed to a robot on flat ground. A camera
whose pitch changes (a robot on a slope, a bouncing cart) moves the true
horizon. With ``vp_row = "estimate"`` the tracker measures, per frame, the
row where its live lines cross (the median of ``line_crossings.crossing_rows``) and reports
the VP at the median of the last ``vp_row_window`` such rows no older than
``vp_row_max_age_s``; a row farther than ``vp_row_max_offset_px`` from the
calibrated horizon is taken as a bad crossing and ignored. Before any
measurement, and once all are too old, the row is the calibrated horizon.
The segment filter and VP voting keep the calibrated horizon either way.
"""

from __future__ import annotations

import math
import statistics
from dataclasses import dataclass

import numpy as np

from beobot_drake.messages import Immutable
from beobot_drake.perception.road.line_crossings import crossing_rows
from beobot_drake.perception.road.road_config import RoadGeometryConfig


@dataclass(frozen=True)
class VpRowState(Immutable):
    """Recent per-frame crossing rows as (stamp, row), oldest first."""

    samples: tuple[tuple[float, float], ...] = ()


def update_vp_row(state: VpRowState, stamp: float, lines: np.ndarray,
                  geometry: RoadGeometryConfig) -> tuple[VpRowState, float]:
    """Fold in one frame's live lines (K, 4); return the new state and the VP row."""
    crossings = crossing_rows(lines)
    row = float(np.median(crossings)) if len(crossings) else math.nan
    samples = state.samples
    if math.isfinite(row) and abs(row - geometry.horizon_row) <= geometry.vp_row_max_offset_px:
        samples = samples + ((float(stamp), float(row)),)
    samples = tuple(s for s in samples[-geometry.vp_row_window:]
                    if stamp - s[0] <= geometry.vp_row_max_age_s)
    if not samples:
        return VpRowState(), geometry.horizon_row
    return VpRowState(samples), float(statistics.median(s[1] for s in samples))
