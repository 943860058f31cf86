"""Route-following "manual driver": the stand-in for the paper's human driver.

§4 evaluates localization on manually driven runs (and §4.1 on runs driven
at fixed lateral offsets). This driver follows the route centre line (plus a
chosen lateral offset) with pure pursuit, slows for turns, waits when the
laser shows something in its corridor, as a careful human would, and stops at
the destination. It is a driver, not part of the brain: it may use the robot's
true pose, exactly as a human driver knows where they are.
"""

from dataclasses import dataclass

import numpy as np

from beobot_drake.driver.driver_config import ManualDriverConfig
from beobot_drake.world.topological_map import Route


@dataclass(frozen=True)
class DriveDecision:
    """One driver command and where on the route it was taken."""

    v: float
    omega: float
    s: float
    finished: bool
    blocked: bool


class RouteFollower:
    """Pure pursuit on the route centre line (plus ``lateral_offset_m``)."""

    def __init__(self, route: Route, config: ManualDriverConfig, max_speed: float) -> None:
        self.route = route
        self.cfg = config
        self.max_speed = max_speed

    def decide(self, x: float, y: float, yaw: float,
               obstacle_xy: np.ndarray | None = None) -> DriveDecision:
        """Command for the pose (x, y, yaw); ``obstacle_xy`` are laser points, body frame."""
        cfg = self.cfg
        s = self.route.project(np.array([x, y]))[0]
        remaining = self.route.length - s
        if remaining < 0.3:
            return DriveDecision(0.0, 0.0, s, True, False)
        target, heading = self.route.point_at(s + cfg.lookahead_m)
        left = np.array([-np.sin(heading), np.cos(heading)])
        target = target + cfg.lateral_offset_m * left
        dx, dy = target[0] - x, target[1] - y
        c, sn = np.cos(yaw), np.sin(yaw)
        bx, by = c * dx + sn * dy, -sn * dx + c * dy
        dist2 = max(bx * bx + by * by, 1e-6)
        curvature = 2.0 * by / dist2
        # Slow down for sharp turns and for the final approach, as a driver does.
        v = min(cfg.cruise_speed, self.max_speed)
        v = min(v, 0.35 / max(abs(curvature), 1e-6), 0.1 + 0.4 * remaining)
        if bx < 0:  # target behind: turn in place towards it
            return DriveDecision(0.0, float(np.sign(by) or 1.0) * 0.6, s, False, False)
        if obstacle_xy is not None and len(obstacle_xy):
            v = min(v, _speed_for_clearance(obstacle_xy))
        return DriveDecision(float(v), float(np.clip(v * curvature, -0.8, 0.8)), s, False,
                             v == 0.0)


# The 60 cm robot's front bumper is 0.30 m ahead of its centre (§3.2).
FRONT_M = 0.30
CORRIDOR_HALF_WIDTH_M = 0.45
STOP_GAP_M = 0.6
APPROACH_GAIN = 0.5
# Below this a driver stops rather than creeps into someone.
MIN_CREEP_SPEED = 0.1
CAUTION_HALF_WIDTH_M = 1.0
CAUTION_GAP_M = 2.0
CAUTION_SPEED = 0.35


def _speed_for_clearance(points: np.ndarray) -> float:
    """Speed limit from laser points (body frame), as a careful human driver slows.

    In the robot's own corridor the speed falls linearly with the gap to the
    nearest point, and the driver stops once that allows less than
    ``MIN_CREEP_SPEED``; anyone close beside the path caps the speed at
    ``CAUTION_SPEED``.
    """
    px, py = points[:, 0], points[:, 1]
    gap = px - FRONT_M
    ahead = gap > -0.1
    in_path = ahead & (np.abs(py) < CORRIDOR_HALF_WIDTH_M)
    limit = np.inf
    if np.any(in_path):
        limit = APPROACH_GAIN * (float(np.min(gap[in_path])) - STOP_GAP_M)
        if limit < MIN_CREEP_SPEED:
            return 0.0
    if np.any(ahead & (np.abs(py) < CAUTION_HALF_WIDTH_M) & (gap < CAUTION_GAP_M)):
        limit = min(limit, CAUTION_SPEED)
    return limit
