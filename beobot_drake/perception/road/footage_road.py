"""Road recognition on recorded or live footage, frame after frame (§3.2.1, Figs. 6, 8, 10).

The same stages as the simulated road modules, without a simulator: the
Canny edge map, the full recognition pipeline (Hough segments, VP voting
Eqs. 5-6, road lines) and the line tracker, then the road heading
estimator (histogram filter and lateral lock, Eq. 7). Off-line there is no
40 ms deadline (Fig. 10), so the full pipeline runs on every frame and its
result joins the tracker on that same frame (no forward projection is
needed); the output is the tracker's, as in the diagram. Footage has no
IMU: the estimator gets a constant heading of 0, so ``heading`` is the
filtered road direction relative to the camera axis (with Eq. 7's lateral
term), and ``lateral`` is in metres only for a camera like the paper's
(``road.heading.mm_per_px``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from beobot_drake.messages import ImuReading, RoadEstimate
from beobot_drake.perception.road.edges import compute_edge_map
from beobot_drake.perception.road.line_tracker import LineTracker, TrackerState
from beobot_drake.perception.road.road_config import RoadConfig, validate_road_config
from beobot_drake.perception.road.road_heading import RoadHeadingEstimator, RoadHeadingState
from beobot_drake.perception.road.road_lines import recognize_road
from beobot_drake.perception.road.road_messages import RoadLines


@dataclass(frozen=True)
class FootageStep:
    """One frame's result: tracked road lines, the full pipeline's, the estimate, wall ms."""

    road: RoadLines
    full: RoadLines
    estimate: RoadEstimate
    ms: float


class FootageRoad:
    """``step(rgb, stamp)`` on consecutive 320x240 RGB frames (module docstring)."""

    def __init__(self, config: RoadConfig, fov_deg: float) -> None:
        validate_road_config(config)
        self._cfg = config
        self._tracker = LineTracker(config.geometry, config.tracking, config.full.lines)
        self._heading = RoadHeadingEstimator(config.heading, fov_deg)
        self._state = TrackerState()
        self._heading_state = RoadHeadingState()
        self._prev_vp = math.nan

    def step(self, rgb: np.ndarray, stamp: float) -> FootageStep:
        """Recognize the road in one frame acquired at ``stamp`` (s, increasing)."""
        cfg = self._cfg
        t0 = time.perf_counter()
        em = compute_edge_map(rgb, stamp, cfg.canny)
        full = recognize_road(em, cfg.geometry, cfg.full, cfg.tracking, self._prev_vp)
        self._prev_vp = full.vp[0] if full.has_vp else self._prev_vp
        self._state, road = self._tracker.step(self._state, em, full)
        ms = 1e3 * (time.perf_counter() - t0)
        imu = ImuReading(stamp=stamp, heading=0.0, yaw_rate=0.0)
        self._heading_state, estimate = self._heading.step(self._heading_state, imu, road)
        return FootageStep(road=road, full=full, estimate=estimate, ms=ms)
