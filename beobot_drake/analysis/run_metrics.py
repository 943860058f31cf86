"""Run metrics from the ground-truth log (§4 evaluation, Table I).

Average speed is distance over total time, as Table I's figures are (e.g.
ATHL low crowd: 401.16 m / 522.21 s = 0.77 m/s). The navigation error of §4.2
is the lateral distance of the robot centre from the road centre.
"""

from dataclasses import dataclass

import numpy as np

from beobot_drake.world.topological_map import Route


@dataclass(frozen=True)
class MotionMetrics:
    distance_m: float
    avg_speed_mps: float
    max_speed_mps: float
    lateral_dev_median_m: float
    lateral_dev_p95_m: float
    progress_m: float


def motion_metrics(log: np.ndarray, route: Route, sim_time: float) -> MotionMetrics:
    """Metrics from (N, 6) samples [t, x, y, yaw, v, omega] along ``route``."""
    if len(log) < 2 or sim_time <= 0:
        return MotionMetrics(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    xy = log[:, 1:3]
    distance = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
    s, lateral, _, _ = route.project(xy)
    dev = np.abs(lateral)
    return MotionMetrics(
        distance_m=distance,
        avg_speed_mps=distance / sim_time,
        max_speed_mps=float(np.max(np.abs(log[:, 4]))),
        lateral_dev_median_m=float(np.median(dev)),
        lateral_dev_p95_m=float(np.percentile(dev, 95)),
        progress_m=float(s[-1]),
    )
