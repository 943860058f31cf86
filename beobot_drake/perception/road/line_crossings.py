"""Where road lines cross: the vanishing point measured off the calibrated horizon (§3.2.1).

§3.2.1 refines the VP from "the intersection of road lines" but keeps it on
the manually calibrated horizon (the VP column is the lines' score-weighted
crossing of the horizon row). The crossing points of pairs of lines also
give the VP row, which is what calibrating the horizon (``horizon_calibration``)
and following a pitching camera (``vp_row_filter``) need. Lines at nearly
the same angle (the two edges of one painted stripe) cross at a badly
conditioned point and are skipped: a pair counts when their directions
differ by at least ``min_angle_deg``.

Lines are rows (x_bottom, y_bottom, x_support, y_support), as in
``RoadLines.lines``; each is x = m y + c.
"""

from __future__ import annotations

import functools
import math

import numpy as np

# Two edges of one stripe differ by a degree or two; a lane's two sides by tens.
MIN_ANGLE_DEG = 10.0


@functools.lru_cache(maxsize=32)
def _pair_index(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Every pair (i < j) of k lines; cached, the tracker asks for the same few k."""
    i, j = np.triu_indices(k, k=1)
    i.flags.writeable = j.flags.writeable = False
    return i, j


def _crossing(lines: np.ndarray,
              min_angle_deg: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(m, c, v) per well-conditioned pair: one line's x = m y + c and the crossing row v."""
    p = np.asarray(lines, dtype=float).reshape(-1, 4)
    if len(p) < 2:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    m = (p[:, 0] - p[:, 2]) / (p[:, 1] - p[:, 3])
    c = p[:, 2] - m * p[:, 3]
    i, j = _pair_index(len(p))
    a = np.arctan(m)
    apart = np.abs(a[i] - a[j]) >= math.radians(min_angle_deg)
    i, j = i[apart], j[apart]
    return m[i], c[i], (c[j] - c[i]) / (m[i] - m[j])


def line_crossings(lines: np.ndarray, min_angle_deg: float = MIN_ANGLE_DEG) -> np.ndarray:
    """(N, 2) crossing points (u, v) of every pair of ``lines`` (K, 4) at least
    ``min_angle_deg`` apart in direction."""
    m, c, v = _crossing(lines, min_angle_deg)
    return np.column_stack([m * v + c, v])


def crossing_rows(lines: np.ndarray, min_angle_deg: float = MIN_ANGLE_DEG) -> np.ndarray:
    """The rows of ``line_crossings`` only (what the VP row filter needs)."""
    return _crossing(lines, min_angle_deg)[2]


def crossing_vp(lines: np.ndarray,
                min_angle_deg: float = MIN_ANGLE_DEG) -> tuple[float, float]:
    """(u, v): the median crossing of ``lines``' well-conditioned pairs, NaN without one.

    The median of the pairs is robust to one stray line among several; with
    two lines it is their crossing.
    """
    pts = line_crossings(lines, min_angle_deg)
    if len(pts) == 0:
        return math.nan, math.nan
    return float(np.median(pts[:, 0])), float(np.median(pts[:, 1]))
