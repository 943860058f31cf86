"""The per-run samples and extras the experiment report pools over seeds (§4, issue 12).

- ``lateral_dev_samples_m``: the navigation error of §4.2 (|lateral offset
  from the road centre|) as 1 s window means of the 30 Hz ground truth, like
  the localization error's windows (§4.1: "average the errors every 30
  samples"), so box plots pool windows over seeds (Figs. 24, 27);
- ``*_samples_avoiding``: whether the planner was in an obstacle-avoidance
  mode at any time of each window (Figs. 22 and 27 split on it);
- ``turns``: turn locations and heading errors (``turn_metrics``, Fig. 23);
- the crowd-navigation metrics (``crowd_metrics``).
"""

from __future__ import annotations

import numpy as np

from beobot_drake.analysis.crowd_metrics import crowd_metrics, path_length_ratio
from beobot_drake.analysis.turn_metrics import turn_records
from beobot_drake.world.crowd_proximity import CrowdProximityLog
from beobot_drake.world.topological_map import Route

WINDOW = 30
AVOIDING_MODES = frozenset({"avoid", "no_path_straight", "spin"})
DIGITS = 4


def window_means(t: np.ndarray, values: np.ndarray,
                 window: int = WINDOW) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(first time, last time, mean) of each full window of ``window`` samples."""
    n = len(values) // window
    t = np.asarray(t, float)[: n * window].reshape(n, window)
    v = np.asarray(values, float)[: n * window].reshape(n, window)
    return t[:, 0], t[:, -1], v.mean(axis=1)


def avoiding_windows(t0: np.ndarray, t1: np.ndarray, rows: list[tuple]) -> list[bool]:
    """For each window [t0, t1]: did a brain row (t, ..., plan mode last) in it avoid?"""
    if not rows:
        return [False] * len(t0)
    t = np.array([r[0] for r in rows], float)
    avoid = np.array([r[6] in AVOIDING_MODES for r in rows], bool)
    csum = np.concatenate([[0], np.cumsum(avoid)])
    lo = np.searchsorted(t, t0, side="left")
    hi = np.searchsorted(t, t1, side="right")
    return [bool(csum[h] - csum[lo_]) for lo_, h in zip(lo, hi, strict=True)]


def _rounded(values: np.ndarray) -> list[float]:
    return [round(float(v), DIGITS) for v in values]


def evaluation_extras(gt_log: np.ndarray, route: Route, crowd_log: CrowdProximityLog | None,
                      brain_rows: list[tuple]) -> dict:
    """Lateral windows (and their avoidance flags when the planner ran), turns, crowd metrics."""
    out: dict = {"turns": turn_records(gt_log, route),
                 "path_length_ratio": path_length_ratio(gt_log, route)}
    if len(gt_log) >= WINDOW:
        lateral = np.abs(np.asarray(route.project(gt_log[:, 1:3])[1], float))
        t0, t1, means = window_means(gt_log[:, 0], lateral)
        out["lateral_dev_samples_m"] = _rounded(means)
        if any(r[6] for r in brain_rows):
            out["lateral_dev_samples_avoiding"] = avoiding_windows(t0, t1, brain_rows)
    if crowd_log is not None:
        out |= crowd_metrics(crowd_log)
    return out
