"""Summary figures of a run from the brain's side log (§4); a manual run logs only localization.

- ``loc_error_*``: the §4.1 localization error (``localization_metrics``);
- ``avoidance_time_s``: seconds the planner spent in an obstacle-avoidance
  maneuver (its ``avoid``, ``no_path_straight`` and ``spin`` modes);
- ``guidance_modes``: the fraction of time the goal manager steered by the
  road estimate, the route map or heading hold (§3.2.3 degraded modes);
- ``loc_error_samples_m``: the 1 s window means behind ``loc_error_*`` (the
  report pools them over seeds, Figs. 18, 21, 22), with
  ``loc_error_samples_avoiding`` when the navigation brain drove;
- ``map_lateral_*``: how often the map-lateral offset (beyond the paper,
  ``navigation/map_lateral.py``) was valid, and, for evaluation only, its
  error against the true offset from the route centre;
- ``landmark_*``: the landmark matches MCL received (§3.1, Eqs. 2-4) and,
  for evaluation only, how far each put the robot from the truth at the
  time it arrived (``landmark_match_error``).
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from beobot_drake.analysis.evaluation_samples import AVOIDING_MODES, avoiding_windows
from beobot_drake.analysis.localization_metrics import (
    avoidance_time,
    landmark_match_errors,
    localization_error,
)
from beobot_drake.messages import LandmarkMatch
from beobot_drake.world.topological_map import Route, TopologicalMap

# A match this far from the truth is beyond the simulated goal's 3 m maximum.
LANDMARK_OUTLIER_M = 3.0


def brain_summary(rows: list[tuple], gt_log: np.ndarray, topo: TopologicalMap,
                  route: Route, matches: list[tuple[float, LandmarkMatch]] = ()) -> dict:
    """Figures from ``BrainLog.rows`` (t, s, valid, goal mode, turning, stop, plan mode,
    map lateral) and ``BrainLog.matches`` (arrival time, match)."""
    if not rows:
        return {}
    t = np.array([r[0] for r in rows], float)
    s = np.array([r[1] if r[2] else np.nan for r in rows], float)
    err = localization_error(topo, route, t, s, gt_log)
    goal_modes = Counter(r[3] for r in rows if r[3])
    plan_modes = [r[6] for r in rows]
    out = {}
    if any(plan_modes):  # the navigation brain drove (a localization-only log has none)
        n = max(1, sum(goal_modes.values()))
        out = {
            "avoidance_time_s": avoidance_time(t, plan_modes, AVOIDING_MODES),
            "guidance_modes": {k: round(v / n, 4) for k, v in sorted(goal_modes.items())},
            "planner_modes": {k: round(v / len(plan_modes), 4)
                              for k, v in sorted(Counter(plan_modes).items()) if k},
        }
    if err is not None:
        out |= {"loc_error_median_m": err.median_m, "loc_error_p75_m": err.p75_m,
                "loc_error_max_m": err.max_m, "loc_error_windows": err.windows,
                "loc_valid_fraction": err.valid_fraction,
                "loc_error_samples_m": [round(v, 4) for v in err.window_means]}
        if any(plan_modes):  # Fig. 22: the windows during obstacle avoidance
            out["loc_error_samples_avoiding"] = avoiding_windows(
                np.array(err.window_t0), np.array(err.window_t1), rows)
    out |= _map_lateral(t, np.array([r[7] if len(r) > 7 else np.nan for r in rows], float),
                        gt_log, route)
    lm_err = landmark_match_errors(route, matches, gt_log)
    if len(lm_err):
        out |= {"landmark_matches": len(lm_err),
                "landmark_match_error_median_m": float(np.median(lm_err)),
                "landmark_match_error_p95_m": float(np.percentile(lm_err, 95)),
                "landmark_match_outliers": int(np.sum(lm_err > LANDMARK_OUTLIER_M))}
    return out


def _map_lateral(t: np.ndarray, lateral: np.ndarray, gt_log: np.ndarray, route: Route) -> dict:
    """Valid fraction and error (m) of the logged map-lateral offsets against the truth's
    signed offset from the route centre at the same times (rows of ``gt_log``: t, x, y,
    ...)."""
    ok = np.isfinite(lateral)
    if not ok.any() or len(gt_log) == 0:
        return {}
    idx = np.clip(np.searchsorted(gt_log[:, 0], t[ok]), 0, len(gt_log) - 1)
    truth = np.asarray(route.project(gt_log[idx, 1:3])[1], float)
    err = np.abs(lateral[ok] - truth)
    return {"map_lateral_valid_fraction": round(float(ok.mean()), 4),
            "map_lateral_error_median_m": float(np.median(err)),
            "map_lateral_error_p95_m": float(np.percentile(err, 95))}
