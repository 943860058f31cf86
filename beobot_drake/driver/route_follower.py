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

from beobot_drake.config import ManualDriverConfig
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
        blocked = obstacle_xy is not None and _in_corridor(obstacle_xy, v)
        if blocked:
            v = 0.0
        return DriveDecision(float(v), float(np.clip(v * curvature, -0.8, 0.8)), s, False,
                             blocked)


def _in_corridor(points: np.ndarray, v: float) -> bool:
    """Anything in a 0.45 m half-width corridor ahead of the 60 cm robot (§3.2)?"""
    reach = 0.55 + 1.2 + 1.5 * v
    px, py = points[:, 0], points[:, 1]
    return bool(np.any((px > 0.0) & (px < reach) & (np.abs(py) < 0.45)))
