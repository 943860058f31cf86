"""Crowd-navigation metrics of a run, as social-navigation benchmarks report them (issue 12).

- ``crowd_min_clearance_m``: the closest approach to a person, the smallest
  gap between the robot's footprint (the 60 x 60 cm box of models/beobot2.sdf,
  §3.2) and a person's body circle (``PERSON_RADIUS_M``) over the run;
  capped at ``CLEARANCE_CAP_M`` when nobody came that near, negative in contact;
- ``crowd_time_within_0p5m_s``: seconds with a person's body closer than
  ``CLOSE_M`` to the footprint;
- ``path_length_ratio``: the distance driven over the route arc length it
  covered (1 on the centre line; detours and weaving make it larger, cutting
  a corner slightly smaller).

From the crowd's proximity log (``world/crowd_proximity.py``) and the
ground-truth log. Not in the paper, which reports only that pedestrians were
aware of the robot (§4.2).
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.world.crowd_proximity import CrowdProximityLog
from beobot_drake.world.crowd_state import PERSON_RADIUS_M
from beobot_drake.world.topological_map import Route

FOOTPRINT_HALF_M = (0.30, 0.30)
CLOSE_M = 0.5
# The log holds people within 4 m of the centre: any gap below this is seen.
CLEARANCE_CAP_M = 3.0
MIN_COVERED_M = 1.0


def footprint_gaps(body_xy: np.ndarray, half: tuple[float, float] = FOOTPRINT_HALF_M,
                   radius: float = PERSON_RADIUS_M) -> np.ndarray:
    """Gap (m) from the footprint box to each person circle at body-frame ``body_xy``."""
    p = np.abs(np.asarray(body_xy, float).reshape(-1, 2))
    outside = np.maximum(p - np.asarray(half), 0.0)
    dist = np.hypot(outside[:, 0], outside[:, 1])
    inside = np.minimum(np.max(p - np.asarray(half), axis=1), 0.0)  # <0 when the centre is in
    return dist + inside - radius


def crowd_metrics(log: CrowdProximityLog) -> dict:
    """``crowd_min_clearance_m`` and ``crowd_time_within_0p5m_s`` of a run's proximity log."""
    nearest = np.array([float(footprint_gaps(p).min()) if len(p) else math.inf
                        for p in log.people])
    dts = np.asarray(log.dts, float)
    clearance = float(min(nearest.min(), CLEARANCE_CAP_M)) if nearest.size else CLEARANCE_CAP_M
    return {"crowd_min_clearance_m": clearance,
            "crowd_time_within_0p5m_s": float(dts[nearest < CLOSE_M].sum())}


def path_length_ratio(gt_log: np.ndarray, route: Route) -> float | None:
    """Distance driven / route arc length covered (rows [t, x, y, ...]); None under 1 m."""
    if len(gt_log) < 2:
        return None
    xy = gt_log[:, 1:3]
    s = np.asarray(route.project(xy)[0], float)
    covered = float(s[-1] - s[0])
    if covered < MIN_COVERED_M:
        return None
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) / covered
