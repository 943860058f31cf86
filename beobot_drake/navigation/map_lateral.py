"""The robot's offset from the road centre, from the laser scan and the map's buildings.

Beyond the paper. §3.2.1 keeps the robot on the road with the road lines
alone: the lateral position is the lines' deviation from a lock taken
wherever the robot was (Eq. 7), so a lock taken off the centre (after an
avoidance, at an intersection where one side's lines vanish, on a
sidewalk's edges) carries the robot along a parallel line, and the paper
reports a lateral median of 1.37 m (§4.2). The location (§3.1) says where
along the route the robot is, but nothing about how far off its centre.

The campus map knows the buildings (their outlines) along every road, and
the LRF sees their walls. For candidate offsets ``d`` from the route centre
line (and small corrections of the odometry heading), the ranges the map
predicts from there are compared beam by beam with the scan: a beam within
the tolerance of the prediction is explained, one that reaches beyond a
predicted wall contradicts the hypothesis, one that ends short of it is a
person or an obstacle in front and says nothing. The best ``d`` wins if it
is supported by enough beams and clearly better than every hypothesis a
metre or more away. Along the route the match is insensitive to the
location's error (walls run along the road), which is why only the
lateral offset and the heading are searched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.messages import Immutable, LaserScan
from beobot_drake.navigation.map_lateral_config import MapLateralConfig
from beobot_drake.sensors.raycast import cast_rays_from_many


@dataclass(frozen=True)
class MapLateral(Immutable):
    """Lateral offset from the route centre line (m, + = robot left of it, REP-103).

    ``stamp`` is the scan's acquisition time; ``heading_offset`` the heading
    correction (rad) that fitted best; ``support`` the beams explained;
    ``margin`` the score's lead over the best hypothesis ``unique_m`` away;
    ``valid`` whether the goal manager may use it.
    """

    stamp: float
    lateral: float
    heading_offset: float
    support: int
    margin: float
    valid: bool


def buildings_near(buildings: np.ndarray, xy: tuple[float, float], radius: float) -> np.ndarray:
    """The boxes (N, 5) [cx, cy, yaw, hx, hy] that reach within ``radius`` of ``xy``."""
    b = np.asarray(buildings, dtype=float).reshape(-1, 5)
    reach = np.hypot(b[:, 3], b[:, 4]) + radius
    return b[np.hypot(b[:, 0] - xy[0], b[:, 1] - xy[1]) <= reach]


class MapLateralMatcher:
    """``estimate(scan, heading, centre, direction) -> MapLateral`` against ``buildings``.

    ``buildings`` are the map's building outlines, boxes (N, 5) [cx, cy, yaw,
    hx, hy] in the world frame; ``mount_x`` is the LRF's position ahead of
    the robot centre (m).
    """

    def __init__(self, buildings: np.ndarray, config: MapLateralConfig,
                 mount_x: float = 0.30) -> None:
        self.buildings = np.asarray(buildings, dtype=float).reshape(-1, 5)
        self.config = config
        self.mount_x = float(mount_x)

    def estimate(self, scan: LaserScan, heading: float, centre: tuple[float, float],
                 direction: float) -> MapLateral:
        """The best lateral offset of a robot heading ``heading`` (rad, world) whose
        nearest route-centre point is ``centre`` on a route piece pointing ``direction``."""
        cfg = self.config
        ranges = np.asarray(scan.ranges, dtype=float)[::cfg.beam_stride]
        angles = scan.angles()[::cfg.beam_stride]
        ok = np.isfinite(ranges) & (ranges > scan.range_min) & (ranges < scan.range_max)
        ranges, angles = np.minimum(ranges[ok], cfg.max_range_m), angles[ok]
        near = buildings_near(self.buildings, centre, cfg.max_range_m + cfg.search_half_width_m)
        if len(near) == 0 or len(ranges) == 0:
            return MapLateral(scan.stamp, math.nan, 0.0, 0, 0.0, False)
        normal = np.array([-math.sin(direction), math.cos(direction)])

        def scores(d: np.ndarray, dh: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            """(score, explained beams) of each hypothesis (offset d[i], heading dh[i])."""
            h = heading + dh
            origins = (np.asarray(centre)[None, :] + d[:, None] * normal[None, :]
                       + self.mount_x * np.stack([np.cos(h), np.sin(h)], axis=1))
            pred = cast_rays_from_many(origins, h[:, None] + angles[None, :], near,
                                       cfg.max_range_m)
            err = np.where(np.isfinite(pred), ranges[None, :] - pred, np.nan)
            with np.errstate(invalid="ignore"):
                explained = np.count_nonzero(np.abs(err) <= cfg.tolerance_m, axis=1)
                through = np.count_nonzero(err > cfg.tolerance_m, axis=1)
            return explained - cfg.contradiction_weight * through, explained

        w = cfg.search_half_width_m
        coarse = np.arange(-w, w + 1e-9, cfg.coarse_step_m)
        coarse_scores, _ = scores(coarse, np.zeros_like(coarse))
        best_coarse = float(coarse[int(np.argmax(coarse_scores))])
        fine = np.arange(best_coarse - cfg.coarse_step_m, best_coarse + cfg.coarse_step_m + 1e-9,
                         cfg.fine_step_m)
        d_grid, dh_grid = (g.ravel() for g in np.meshgrid(fine, cfg.heading_offsets(),
                                                           indexing="ij"))
        fine_scores, fine_support = scores(d_grid, dh_grid)
        k = int(np.argmax(fine_scores))
        best, support = float(fine_scores[k]), int(fine_support[k])
        d_best, dh_best = float(d_grid[k]), float(dh_grid[k])
        far = np.abs(coarse - d_best) >= cfg.unique_m
        rival = float(coarse_scores[far].max()) if np.any(far) else -math.inf
        margin = best - rival
        valid = (support >= cfg.min_support and margin >= cfg.min_margin
                 and abs(d_best) < w - cfg.coarse_step_m)
        return MapLateral(scan.stamp, d_best, dh_best, support, float(margin), bool(valid))
