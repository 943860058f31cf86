"""Dynamic window approach for the motor command (§3.2.3; Fox, Burgard and Thrun 1997).

"only considering commands within the allowable velocity space based on the
estimated velocity calculated from the previous command, its execution delay,
and motor and body dynamics ... accurately simulates each resulting arc
trajectory ... modeling the robot shape to test whether any part of the robot
would hit an obstacle ... selects a motor command that is expected to best
achieve the target heading and velocity, while staying clear of the
obstacles" (Fig. 13, orange).

Motion model (the plant's, ``plant/drive_model.py``): each wheel's speed
follows its target with a first-order lag tau whose rate is clipped at the
wheel acceleration limit a, in closed form. A command issued now takes effect
after the execution delay; until then the previous command acts. The window
holds the wheel-speed targets within +-a*tau of the wheel speeds predicted at
that time: a larger step only saturates the same acceleration.

Each candidate has two simulated trajectories over the horizon:
- its arc: the command held (what Fig. 13 draws; it scores heading, speed
  and clearance);
- its stopping trajectory: the command held for ``commit_s``, then full
  braking to rest. A command is admissible (Fox et al.'s "admissible
  velocities": the robot can stop before any obstacle) when its stopping
  trajectory is collision free. As ``commit_s`` covers the next replanning
  instant plus the execution delay, braking stays available next time.
Collision means a scan point inside the square footprint inflated by the
safety margin at any sampled pose; the margin covers the footprint's motion
between samples, so the swept footprint is checked, not only the samples.

Candidates are ranked by the score; the best admissible one wins. Cheap bounds
from an obstacle raster settle most trajectories, the rest get the exact test,
lazily in rank order. If none is admissible, the robot stops (v = 0) and
rotates toward the target if that is safe.

Moving obstacles (``MovingObstacles``: circles at constant velocity, from the
scan tracker) extend Fox et al.'s admissibility to a dynamic scene the way
passive motion safety does (Fraichard 2007; Macek et al. 2009): a command is
admissible when its stopping trajectory never touches a predicted obstacle
while the robot is still moving toward it. If a pedestrian then walks into
the stopped robot, the robot is at rest (the fault rule of
``world/collision_log.py``). The footprint keeps a margin from a predicted
circle that grows over the prediction time t as m0 + r t + a t^2 / 2: the
velocity estimate's error and a walker's change of course (an unknown
acceleration up to a) spread the prediction. Fast commands stop late, where
the margin is wide, so near walkers the robot slows down like a careful
driver before it has to stop. The arcs' clearance term scores the predicted
positions too, so arcs that swerve off a walker's line win before braking
becomes necessary. ``yielded`` marks a choice where a better-ranked command
was refused for a moving obstacle alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from beobot_drake.messages import Immutable
from beobot_drake.navigation.planner_config import DwaConfig, RobotConfig


def wrap(angle: np.ndarray | float) -> np.ndarray | float:
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class DwaResult(Immutable):
    """The chosen command and its simulated trajectories.

    ``arc`` holds poses (f, l, yaw) in the map metric frame at
    ``DynamicWindow.times`` with the command held (Fig. 13 orange);
    ``stopping`` the same with braking after the commit time. ``kind`` is
    "window" (best admissible command of the window), "rotate" or "stop"
    (nothing in the window was admissible); ``safe`` says whether the returned
    command's stopping trajectory is collision free; ``yielded`` that a
    better-ranked command (or, for "rotate"/"stop", any) was refused only for
    a moving obstacle.
    """

    v: float
    omega: float
    arc: np.ndarray = field(repr=False)
    stopping: np.ndarray = field(repr=False)
    kind: str
    safe: bool
    n_candidates: int
    yielded: bool = False


@dataclass(frozen=True)
class MovingObstacles(Immutable):
    """Obstacles moving at constant velocity, map metric frame at the scan time.

    ``centre`` (M, 2) and ``velocity`` (M, 2) of circles of ``radius`` (M,).
    """

    centre: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)), repr=False)
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    def __len__(self) -> int:
        return len(self.centre)


NO_MOVERS = MovingObstacles()


class DynamicWindow:
    """DWA for a differential drive with a square footprint (see module doc)."""

    def __init__(self, robot: RobotConfig, config: DwaConfig) -> None:
        self.robot = robot
        self.config = config
        self.half = 0.5 * max(robot.length, robot.width)
        self.inflated = self.half + config.safety_margin_m
        # Between samples the footprint's corners move at most this far.
        sweep = config.step_s * (robot.top_speed + config.max_omega * self.half * math.sqrt(2.0))
        if config.safety_margin_m < 0.5 * sweep:
            raise ValueError(f"dwa.safety_margin_m = {config.safety_margin_m!r}: must be at "
                             f"least half the footprint's motion per step ({0.5 * sweep:.3f} m "
                             f"for step_s = {config.step_s!r})")
        n_delay = max(1, math.ceil(config.execution_delay_s / config.step_s - 1e-9))
        n_main = max(1, round(config.horizon_s / config.step_s))
        delay_t = np.linspace(0.0, config.execution_delay_s, n_delay + 1)
        self._delay_t = delay_t[1:]
        self._main_t = config.step_s * np.arange(1, n_main + 1)
        self._commit_k = min(n_main, max(1, round(config.commit_s / config.step_s)))
        self.times = np.concatenate([[0.0], delay_t[1:], delay_t[-1] + self._main_t])
        self.half_diagonal = self.half * math.sqrt(2.0)
        self._moving_margin = (config.moving_margin_m + config.moving_margin_rate * self.times
                               + 0.5 * config.moving_margin_accel * self.times ** 2)
        # _guard[k, j]: sample j lies within rest_guard_s before sample k.
        lag = self.times[:, None] - self.times[None, :]
        self._guard = ((lag >= -1e-9) & (lag <= config.rest_guard_s + 1e-9)).astype(float)
        self._heading_k = int(np.argmin(np.abs(self.times - config.heading_time_s)))
        self.reach = (robot.top_speed * self.times[-1] + self.inflated * math.sqrt(2.0)
                      + config.clearance_cap_m)

    # ---- motion model -------------------------------------------------------
    def _wheel_targets(self, v: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(left, right) targets, scaled like the drive so neither exceeds the top speed."""
        b = self.robot.half_track
        left, right = v - omega * b, v + omega * b
        peak = np.maximum(np.maximum(np.abs(left), np.abs(right)), 1e-12)
        scale = np.minimum(1.0, self.robot.top_speed / peak)
        return left * scale, right * scale

    def _lag(self, w: np.ndarray, target: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Wheel speeds (..., len(t)) after times ``t`` of the rate-clipped first-order lag."""
        tau, a = self.robot.motor_time_constant, self.robot.max_wheel_accel
        e = (target - w)[..., None]
        mag = np.abs(e)
        t_sat = np.maximum(mag - a * tau, 0.0) / a
        left = np.where(t <= t_sat, mag - a * t,
                        np.minimum(mag, a * tau) * np.exp(-np.maximum(t - t_sat, 0.0) / tau))
        return target[..., None] - np.sign(e) * left

    def predicted_wheels(self, v0: float, omega0: float,
                         previous: tuple[float, float]) -> tuple[float, float]:
        """(left, right) wheel speeds when a command issued now takes effect."""
        b = self.robot.half_track
        tl, tr = self._wheel_targets(np.array([previous[0]]), np.array([previous[1]]))
        d = np.array([self.config.execution_delay_s])
        wl = self._lag(np.array([v0 - omega0 * b]), tl, d)[0, 0]
        wr = self._lag(np.array([v0 + omega0 * b]), tr, d)[0, 0]
        return float(wl), float(wr)

    def candidates(self, v0: float, omega0: float,
                   previous: tuple[float, float]) -> np.ndarray:
        """Commands (C, 2) of (v, omega) in the dynamic window; v >= 0 (no reversing, §3.2.3).

        Yaw rates beyond ``max_omega`` are clipped to it. A wheel measured
        faster than the top speed (an odometry glitch) gets the top speed as
        its only target: the window then lies wholly beyond the limit.
        """
        r, cfg = self.robot, self.config
        span = r.max_wheel_accel * r.motor_time_constant
        axes = []
        for w in self.predicted_wheels(v0, omega0, previous):
            lo, hi = np.clip([w - span, w + span], -r.top_speed, r.top_speed)
            axes.append(np.linspace(lo, hi, cfg.wheel_samples) if hi > lo else np.array([lo]))
        wl, wr = (a.ravel() for a in np.meshgrid(*axes, indexing="ij"))
        om = np.clip((wr - wl) / (2.0 * r.half_track), -cfg.max_omega, cfg.max_omega)
        cmd = np.unique(np.stack([0.5 * (wl + wr), om], axis=1), axis=0)
        return cmd[cmd[:, 0] >= -1e-9]

    def simulate(self, v0: float, omega0: float, previous: tuple[float, float],
                 commands: np.ndarray, heading0: float,
                 brake: bool = False) -> np.ndarray:
        """Poses (C, T, 3) of (f, l, yaw) at ``self.times`` per command, from (0, 0, heading0).

        With ``brake`` the wheel targets drop to zero ``commit_s`` after the
        command takes effect (the stopping trajectory).
        """
        b = self.robot.half_track
        cmd = np.asarray(commands, dtype=float).reshape(-1, 2)
        n = len(cmd)
        pl, pr = self._wheel_targets(np.array([previous[0]]), np.array([previous[1]]))
        w0 = np.array([v0 - omega0 * b, v0 + omega0 * b])
        delay = self._lag(w0, np.concatenate([pl, pr]), self._delay_t)  # (2, n_delay)
        wheels = []
        for side, target in enumerate(self._wheel_targets(cmd[:, 0], cmd[:, 1])):
            start = np.full(n, delay[side, -1])
            if brake:
                k = self._commit_k
                held = self._lag(start, target, self._main_t[:k])
                rest = self._lag(held[:, -1], np.zeros(n), self._main_t[k:] - self._main_t[k - 1])
                main = np.concatenate([held, rest], axis=1)
            else:
                main = self._lag(start, target, self._main_t)
            first = np.broadcast_to(np.r_[w0[side], delay[side]], (n, delay.shape[1] + 1))
            wheels.append(np.concatenate([first, main], axis=1))
        wl, wr = wheels
        v, om = 0.5 * (wl + wr), (wr - wl) / (2.0 * b)
        h = np.diff(self.times)
        v_avg, om_avg = 0.5 * (v[:, 1:] + v[:, :-1]), 0.5 * (om[:, 1:] + om[:, :-1])
        yaw = heading0 + np.concatenate([np.zeros((n, 1)), np.cumsum(om_avg * h, axis=1)], 1)
        mid = 0.5 * (yaw[:, 1:] + yaw[:, :-1])
        zero = np.zeros((n, 1))
        x = np.concatenate([zero, np.cumsum(v_avg * np.cos(mid) * h, axis=1)], axis=1)
        y = np.concatenate([zero, np.cumsum(v_avg * np.sin(mid) * h, axis=1)], axis=1)
        return np.stack([x, y, yaw], axis=-1)

    # ---- collision tests ----------------------------------------------------
    def collides(self, poses: np.ndarray, obstacles: np.ndarray) -> bool:
        """Exact test: does an obstacle (M, 2) enter the inflated square at any pose (T, 3)?"""
        a = self.inflated
        lo = poses[:, :2].min(axis=0) - a * math.sqrt(2.0)
        hi = poses[:, :2].max(axis=0) + a * math.sqrt(2.0)
        obs = obstacles[np.all((obstacles >= lo) & (obstacles <= hi), axis=1)]
        if len(obs) == 0:
            return False
        rel = ((obs[:, 0] + 1j * obs[:, 1])[None, :]
               - (poses[:, 0] + 1j * poses[:, 1])[:, None]) * np.exp(-1j * poses[:, 2])[:, None]
        return bool(np.any((np.abs(rel.real) < a) & (np.abs(rel.imag) < a)))

    def _centre_distance(self, poses: np.ndarray, obstacles: np.ndarray) -> np.ndarray:
        """Distance from pose centres to the nearest obstacle, from a raster EDT (+-h sqrt 2)."""
        h = self.config.raster_cell_m
        n = int(math.ceil(2.0 * self.reach / h))
        idx = np.floor((obstacles + self.reach) / h).astype(int)
        idx = idx[np.all((idx >= 0) & (idx < n), axis=1)]
        if len(idx) == 0:
            return np.full(poses.shape[:-1], math.inf)
        free = np.ones((n, n), dtype=bool)
        free[idx[:, 0], idx[:, 1]] = False
        dist = ndimage.distance_transform_edt(free) * h
        pi = np.clip(np.floor((poses[..., :2] + self.reach) / h).astype(int), 0, n - 1)
        return dist[pi[..., 0], pi[..., 1]]

    def _near_movers(self, movers: MovingObstacles) -> MovingObstacles:
        """The movers whose predicted circles can come within the horizon's reach."""
        if len(movers) == 0:
            return movers
        t = self.times[-1]
        gap = (np.hypot(movers.centre[:, 0], movers.centre[:, 1]) - movers.radius
               - t * np.hypot(movers.velocity[:, 0], movers.velocity[:, 1]))
        keep = gap <= self.robot.top_speed * t + self.half_diagonal + self._moving_margin[-1]
        return MovingObstacles(movers.centre[keep], movers.velocity[keep], movers.radius[keep])

    def _mover_gaps(self, poses: np.ndarray, movers: MovingObstacles
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gap (C, T, M) from the square footprint to each mover's predicted circle at
        each pose's time, and the pose-to-mover vectors' x and y (C, T, M)."""
        px = movers.centre[:, 0] + self.times[:, None] * movers.velocity[:, 0]
        py = movers.centre[:, 1] + self.times[:, None] * movers.velocity[:, 1]
        dx, dy = px - poses[..., 0, None], py - poses[..., 1, None]
        c, s = np.cos(poses[..., 2, None]), np.sin(poses[..., 2, None])
        ex = np.maximum(np.abs(c * dx + s * dy) - self.half, 0.0)
        ey = np.maximum(np.abs(c * dy - s * dx) - self.half, 0.0)
        return np.sqrt(ex * ex + ey * ey) - movers.radius, dx, dy

    def moving_contacts(self, poses: np.ndarray, movers: MovingObstacles) -> np.ndarray:
        """Per trajectory (C, T, 3): does the robot drive into a predicted mover?

        It does at a sample within the margin of a mover when the gap between
        them shrinks (or may: the mover's speed away from the robot may be
        ``moving_speed_margin_mps`` less than estimated), the rim point facing
        the mover advances toward it, and the speed of the robot's rim,
        |v| + |omega| r, exceeded ``fault_speed_mps`` within ``rest_guard_s``
        before (the collision log's fault rule, with the margin). So a walker
        may walk into a robot at rest, or overtake it, but the robot must not
        advance on one. The guard keeps the robot from creeping up to a
        walker's predicted path: a stop that ends just in time for the
        prediction ends too late for a walker a little faster. Velocities are
        backward differences over ``times``.
        """
        out = np.zeros(len(poses), dtype=bool)
        if len(movers) == 0:
            return out
        gap, dx, dy = self._mover_gaps(poses, movers)
        # Only the few samples within the margin need the direction tests.
        ci, ti, mi = np.nonzero(gap < self._moving_margin[:, None])
        if len(ci) == 0:
            return out
        h = np.diff(self.times)
        vel = np.diff(poses, axis=1) / h[None, :, None]
        vel = np.concatenate([vel[:, :1], vel], axis=1)
        rim = np.abs(vel[..., 2]) * self.half_diagonal
        speed = np.hypot(vel[..., 0], vel[..., 1]) + rim
        moved = (speed > self.config.fault_speed_mps).astype(float) @ self._guard.T > 0.0
        ux, uy = dx[ci, ti, mi], dy[ci, ti, mi]
        dist = np.maximum(np.hypot(ux, uy), 1e-9)
        toward = (vel[ci, ti, 0] * ux + vel[ci, ti, 1] * uy) / dist
        away = (movers.velocity[mi, 0] * ux + movers.velocity[mi, 1] * uy) / dist
        # The gap shrinks when the mover recedes slower than the robot advances,
        # give or take the error of the mover's velocity estimate.
        drives_into = ((away < toward + self.config.moving_speed_margin_mps)
                       & (toward + rim[ci, ti] > 0.0) & moved[ci, ti])
        out[ci[drives_into]] = True
        return out

    # ---- choice -------------------------------------------------------------
    def choose(self, obstacles: np.ndarray, v0: float, omega0: float,
               previous: tuple[float, float], heading0: float, target_heading: float,
               target_speed: float, movers: MovingObstacles = NO_MOVERS) -> DwaResult:
        """Best admissible command toward ``target_heading`` at ``target_speed`` (map frame).

        ``obstacles`` are static scan points; ``movers`` the moving obstacles.
        """
        cfg, r = self.config, self.robot
        obs = np.asarray(obstacles, dtype=float).reshape(-1, 2)
        obs = obs[np.hypot(obs[:, 0], obs[:, 1]) <= self.reach]
        movers = self._near_movers(movers)
        cmds = self.candidates(v0, omega0, previous)
        arcs = self.simulate(v0, omega0, previous, cmds, heading0)
        stops = self.simulate(v0, omega0, previous, cmds, heading0, brake=True)
        both = self._centre_distance(np.concatenate([arcs, stops], axis=1), obs)
        arc_dist, stop_dist = both[:, :arcs.shape[1]], both[:, arcs.shape[1]:]
        slack = cfg.raster_cell_m * math.sqrt(2.0)
        doomed = np.any(stop_dist + slack <= self.inflated, axis=1)
        clear = np.all(stop_dist - slack > self.inflated * math.sqrt(2.0), axis=1)
        hit_moving = self.moving_contacts(stops, movers)

        err = np.abs(wrap(arcs[:, self._heading_k, 2] - target_heading))
        err_now = abs(float(wrap(heading0 - target_heading)))
        speed_goal = max(0.0, target_speed) * max(0.0, math.cos(err_now))
        gap = np.min(arc_dist, axis=1) - self.half
        if len(movers):
            gap = np.minimum(gap, self._mover_gaps(arcs, movers)[0].min(axis=(1, 2)))
        clearance = np.clip(gap, 0.0, cfg.clearance_cap_m)
        score = (cfg.heading_weight * (1.0 - err / math.pi)
                 + cfg.speed_weight * (1.0 - np.abs(cmds[:, 0] - speed_goal) / r.top_speed)
                 + cfg.clearance_weight * clearance / cfg.clearance_cap_m)
        yielded = False
        for i in np.argsort(-score, kind="stable"):
            if doomed[i]:
                continue
            if hit_moving[i]:
                yielded = yielded or bool(clear[i] or not self.collides(stops[i], obs))
                continue
            if clear[i] or not self.collides(stops[i], obs):
                return DwaResult(float(cmds[i, 0]), float(cmds[i, 1]), arcs[i], stops[i],
                                 "window", True, len(cmds), yielded)
        turn = math.copysign(cfg.fallback_rate, float(wrap(target_heading - heading0)))
        rotate = self.evaluate(obs, v0, omega0, previous, heading0, (0.0, turn), "rotate",
                               movers)
        if rotate.safe:
            return replace(rotate, n_candidates=len(cmds), yielded=yielded)
        stop = self.evaluate(obs, v0, omega0, previous, heading0, (0.0, 0.0), "stop", movers)
        return replace(stop, n_candidates=len(cmds), yielded=yielded)

    def evaluate(self, obstacles: np.ndarray, v0: float, omega0: float,
                 previous: tuple[float, float], heading0: float,
                 command: tuple[float, float], kind: str,
                 movers: MovingObstacles = NO_MOVERS) -> DwaResult:
        """One given ``command``: its trajectories and whether it is admissible."""
        obs = np.asarray(obstacles, dtype=float).reshape(-1, 2)
        cmd = np.array([command], dtype=float)
        arc = self.simulate(v0, omega0, previous, cmd, heading0)[0]
        stop = self.simulate(v0, omega0, previous, cmd, heading0, brake=True)[0]
        safe = not self.collides(stop, obs) and not self.moving_contacts(stop[None], movers)[0]
        return DwaResult(float(command[0]), float(command[1]), arc, stop, kind, safe, 1)
