"""Localization error of §4.1: longitudinal distance along the graph to the truth.

Samples at 30 Hz of (estimate, truth), both as arc lengths on the route, are
turned into graph distances and averaged over windows of 30 samples (§4.1:
"averaged per 30 samples"); the summary reports the median, 75th percentile
and maximum of the window means (the paper: median 0.97 m, max 7.15 m).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from beobot_drake.localization.observations import match_arc_length
from beobot_drake.messages import LandmarkMatch
from beobot_drake.world.topological_map import Route, TopologicalMap

WINDOW = 30


@dataclass(frozen=True)
class LocalizationError:
    median_m: float
    p75_m: float
    max_m: float
    windows: int
    valid_fraction: float
    # Each window's mean error and its first and last sample time (the report's samples).
    window_means: tuple[float, ...] = ()
    window_t0: tuple[float, ...] = ()
    window_t1: tuple[float, ...] = ()


def localization_error(topo: TopologicalMap, route: Route, t_est: np.ndarray,
                       s_est: np.ndarray, gt_log: np.ndarray) -> LocalizationError | None:
    """Window-averaged errors; ``gt_log`` rows are [t, x, y, ...]; NaN estimates are invalid.

    Returns None when there are fewer than ``WINDOW`` valid samples.
    """
    t_est = np.asarray(t_est, float)
    s_est = np.asarray(s_est, float)
    valid = np.isfinite(s_est)
    if valid.sum() < WINDOW or len(gt_log) < 2:
        return None
    s_true = true_arc_length(route, t_est[valid], gt_log)
    err = np.asarray(topo.graph_distance(route, s_est[valid], s_true), float)
    n = len(err) // WINDOW
    means = err[: n * WINDOW].reshape(n, WINDOW).mean(axis=1)
    t_win = t_est[valid][: n * WINDOW].reshape(n, WINDOW)
    return LocalizationError(float(np.median(means)), float(np.percentile(means, 75)),
                             float(means.max()), n, float(valid.mean()),
                             tuple(means.tolist()), tuple(t_win[:, 0].tolist()),
                             tuple(t_win[:, -1].tolist()))


def true_arc_length(route: Route, t: np.ndarray, gt_log: np.ndarray) -> np.ndarray:
    """The truth's arc length on ``route`` at times ``t`` (``gt_log`` rows [t, x, y, ...])."""
    gx = np.interp(t, gt_log[:, 0], gt_log[:, 1])
    gy = np.interp(t, gt_log[:, 0], gt_log[:, 2])
    return np.asarray(route.project(np.c_[gx, gy])[0], float)


def _located(route: Route, matches: list[tuple[float, LandmarkMatch]], gt_log: np.ndarray):
    """(arrival time, match, arc length) of the matches whose landmark is on ``route``,
    and the truth's arc length at each arrival (NaN without a ground-truth log)."""
    rows = [(t, m, match_arc_length(route, m)) for t, m in matches]
    rows = [r for r in rows if r[2] is not None]
    if rows and len(gt_log) >= 2:
        return rows, true_arc_length(route, np.array([r[0] for r in rows]), gt_log)
    return rows, np.full(len(rows), math.nan)


def landmark_match_errors(route: Route, matches: list[tuple[float, LandmarkMatch]],
                          gt_log: np.ndarray) -> np.ndarray:
    """|where each match puts the robot - the truth| (m) when it arrives; matches whose
    landmark is off the route are left out."""
    rows, true_s = _located(route, matches, gt_log)
    if len(gt_log) < 2:
        return np.zeros(0)
    return np.abs(np.array([r[2] for r in rows], float) - true_s)


LANDMARK_CSV_COLUMNS = ("arrival_s", "frame_stamp_s", "landmark_id", "segment", "offset_m",
                        "score", "match_s_m", "true_s_m", "error_m")


def write_landmark_matches(path: Path, route: Route,
                           matches: list[tuple[float, LandmarkMatch]],
                           gt_log: np.ndarray) -> None:
    """One CSV row per landmark match on the route; ``true_s_m`` and ``error_m`` are
    evaluation only (the truth at arrival)."""
    located, true_s = _located(route, matches, gt_log)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(LANDMARK_CSV_COLUMNS)
        for (t, m, s), s_true in zip(located, true_s, strict=True):
            w.writerow([f"{t:.3f}", f"{m.stamp:.3f}", m.landmark_id, m.segment_id,
                        f"{m.offset_m:.3f}", f"{m.score:.3f}", f"{s:.3f}", f"{s_true:.3f}",
                        f"{abs(s - s_true):.3f}"])


def avoidance_time(t: np.ndarray, plan_mode: list[str], avoiding_modes: set[str]) -> float:
    """Seconds during which the planner reported an obstacle-avoidance mode."""
    t = np.asarray(t, float)
    if len(t) < 2:
        return 0.0
    dt = np.diff(t, append=t[-1])
    flags = np.array([m in avoiding_modes for m in plan_mode])
    return float(dt[flags].sum())
