"""Calibrate the horizon row from footage of a straight road (§3.2.1's "manually calibrated
horizon line", measured instead of guessed).

On a flat straight road every road line passes through the vanishing point,
which lies on the horizon. So the horizon row is where the road lines cross.
Each frame goes through the full recognition pipeline (§3.2.1, Fig. 6 top,
Eqs. 5-6) with the current guess of the horizon (the segment filter and the
VP voting need one), and its road lines' median crossing row
(``line_crossings.crossing_vp``, pairs at least 10 deg apart) is the frame's
measurement. The estimate is the median of the frames' rows, robust to
frames whose lines were a car edge or a shadow; its spread is the MAD
(scaled by 1.4826 to a normal's sigma) and the interquartile range. The
guess starts at ``start_row`` (a level camera's principal row) and is
replaced by the estimate until it moves less than ``tol_px``: segments are
kept below the guessed horizon, so a guess far off loses, or adds, a few.
A guess 15 px off can lose them all (a shallow line crosses a wrong horizon
50 px from the VP and no longer votes for it), so the first guess is the
best of a sweep of rows around ``start_row``: the one at which the most
frames (of a subsample) give a crossing.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from beobot_drake.perception.road.line_crossings import crossing_vp
from beobot_drake.perception.road.road_config import RoadConfig
from beobot_drake.perception.road.road_lines import recognize_road
from beobot_drake.perception.road.road_messages import EdgeMap

# MAD x 1.4826 estimates the standard deviation of normally distributed rows.
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class HorizonEstimate:
    """The calibrated horizon row (working pixels), its spread and the per-frame rows."""

    row: float
    mad_px: float
    iqr_px: float
    frames: int
    frames_used: int
    iterations: int
    rows: np.ndarray

    def as_dict(self) -> dict:
        """The summary fields (for the camera YAML's ``calibration`` record)."""
        return {"horizon_row_work": round(self.row, 3), "mad_px": round(self.mad_px, 3),
                "iqr_px": round(self.iqr_px, 3), "frames": self.frames,
                "frames_used": self.frames_used, "iterations": self.iterations}


def frame_crossing_rows(edge_maps: Sequence[EdgeMap], config: RoadConfig,
                        horizon_row: float) -> np.ndarray:
    """Per frame, the road lines' median crossing row with the horizon guessed at
    ``horizon_row`` (NaN where fewer than two well-separated lines were found)."""
    geometry = replace(config.geometry, horizon_row=float(horizon_row))
    rows = np.full(len(edge_maps), math.nan)
    prev = math.nan
    for k, em in enumerate(edge_maps):
        road = recognize_road(em, geometry, config.full, config.tracking, prev)
        prev = road.vp[0] if road.has_vp else prev
        rows[k] = crossing_vp(road.lines)[1]
    return rows


def robust_row(rows: np.ndarray) -> tuple[float, float, float]:
    """(median, scaled MAD, IQR) of the finite ``rows``; NaNs without any."""
    r = np.asarray(rows, dtype=float)
    r = r[np.isfinite(r)]
    if len(r) == 0:
        return math.nan, math.nan, math.nan
    med = float(np.median(r))
    q1, q3 = np.percentile(r, [25.0, 75.0])
    return med, MAD_TO_SIGMA * float(np.median(np.abs(r - med))), float(q3 - q1)


def sweep_start(edge_maps: Sequence[EdgeMap], config: RoadConfig, start_row: float,
                sweep_px: float, step_px: float, frames: int) -> float:
    """The row within +-``sweep_px`` of ``start_row`` (every ``step_px``) at which the most
    of ``frames`` evenly spread frames give a crossing; the nearest to ``start_row`` on ties."""
    height = edge_maps[0].shape[0]
    top = height - 2.0 - config.geometry.support_offset_px
    offsets = np.arange(-sweep_px, sweep_px + 0.5 * step_px, step_px)
    guesses = [g for g in start_row + offsets[np.argsort(np.abs(offsets), kind="stable")]
               if 1.0 <= g <= top]
    pick = np.unique(np.linspace(0, len(edge_maps) - 1, min(frames, len(edge_maps))).astype(int))
    subset = [edge_maps[k] for k in pick]
    counts = [int(np.isfinite(frame_crossing_rows(subset, config, g)).sum()) for g in guesses]
    return float(guesses[int(np.argmax(counts))]) if guesses else float(start_row)


def estimate_horizon(edge_maps: Sequence[EdgeMap], config: RoadConfig, start_row: float,
                     *, tol_px: float = 0.25, max_iterations: int = 8, min_frames: int = 5,
                     sweep_px: float = 40.0, sweep_step_px: float = 8.0,
                     sweep_frames: int = 30) -> HorizonEstimate:
    """The horizon row of a straight-road clip (module docstring).

    Raises ``ValueError`` when fewer than ``min_frames`` frames gave a crossing.
    """
    if not edge_maps:
        raise ValueError("estimate_horizon: no frames")
    guess = sweep_start(edge_maps, config, float(start_row), sweep_px, sweep_step_px,
                        sweep_frames)
    rows, iterations = np.zeros(0), 0
    height = edge_maps[0].shape[0]
    while iterations < max_iterations:
        iterations += 1
        rows = frame_crossing_rows(edge_maps, config, guess)
        row, _, _ = robust_row(rows)
        if not math.isfinite(row):
            break
        # Keep the guess on the image: the support line must stay above the bottom.
        row = min(max(row, 1.0), height - 2.0 - config.geometry.support_offset_px)
        moved, guess = abs(row - guess), row
        if moved < tol_px:
            break
    used = int(np.isfinite(rows).sum())
    if used < min_frames:
        raise ValueError(f"estimate_horizon: only {used} of {len(edge_maps)} frames had two "
                         f"road lines that cross (need {min_frames}); use a clip of a straight "
                         "road with both of its sides or lane markings in view")
    row, mad, iqr = robust_row(rows)
    return HorizonEstimate(row=row, mad_px=mad, iqr_px=iqr, frames=len(edge_maps),
                           frames_used=used, iterations=iterations, rows=rows)
