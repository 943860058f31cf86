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


@dataclass(frozen=True)
class DriveDecision:
    """One driver command and where on the route it was taken."""

    v: float
    omega: float
    s: float
    finished: bool
    blocked: bool


class Polyline:
    """A route centre line with arc-length lookup."""

    def __init__(self, points: np.ndarray) -> None:
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2:
            raise ValueError(f"route polyline must be (N>=2, 2), got shape {pts.shape}")
        seg = np.diff(pts, axis=0)
        keep = np.r_[True, np.linalg.norm(seg, axis=1) > 1e-9]
        self.points = pts[keep]
        self._seg = np.diff(self.points, axis=0)
        self._len = np.linalg.norm(self._seg, axis=1)
        self.s = np.r_[0.0, np.cumsum(self._len)]
        self.length = float(self.s[-1])

    def project(self, xy: np.ndarray, s_hint: float | None = None,
                window: float = 15.0) -> tuple[float, float]:
        """Arc length of the closest point and signed lateral offset (left > 0).

        With ``s_hint`` only segments within ``window`` m are searched, so a
        route that passes near itself does not jump.
        """
        i0, i1 = 0, len(self._seg)
        if s_hint is not None:
            i0 = max(0, int(np.searchsorted(self.s, s_hint - window)) - 1)
            i1 = min(len(self._seg), int(np.searchsorted(self.s, s_hint + window)) + 1)
        a = self.points[i0:i1]
        d = self._seg[i0:i1]
        ln2 = np.maximum(self._len[i0:i1] ** 2, 1e-12)
        u = np.clip(((xy - a) * d).sum(axis=1) / ln2, 0.0, 1.0)
        foot = a + u[:, None] * d
        dist = np.linalg.norm(xy - foot, axis=1)
        k = int(np.argmin(dist))
        cross = d[k, 0] * (xy[1] - a[k, 1]) - d[k, 1] * (xy[0] - a[k, 0])
        return float(self.s[i0 + k] + u[k] * self._len[i0 + k]), float(
            np.sign(cross) * dist[k])

    def point_at(self, s: float) -> tuple[np.ndarray, float]:
        """Point and heading at arc length ``s`` (clamped to the ends)."""
        s = min(max(s, 0.0), self.length)
        i = min(int(np.searchsorted(self.s, s, side="right")) - 1, len(self._seg) - 1)
        u = (s - self.s[i]) / max(self._len[i], 1e-12)
        d = self._seg[i]
        return self.points[i] + u * d, float(np.arctan2(d[1], d[0]))


class RouteFollower:
    """Pure pursuit on the route centre line (plus ``lateral_offset_m``)."""

    def __init__(self, route: Polyline, config: ManualDriverConfig, max_speed: float) -> None:
        self.route = route
        self.cfg = config
        self.max_speed = max_speed

    def decide(self, x: float, y: float, yaw: float, s_hint: float | None,
               obstacle_xy: np.ndarray | None = None) -> DriveDecision:
        """Command for the pose (x, y, yaw); ``obstacle_xy`` are laser points, body frame."""
        cfg = self.cfg
        s, _ = self.route.project(np.array([x, y]), s_hint)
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
        v = min(v, 0.35 / max(abs(curvature), 1e-6), 0.25 + 0.5 * remaining)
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
