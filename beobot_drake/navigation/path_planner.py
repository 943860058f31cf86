"""Path generation and the motor command (§3.2.3; Figs. 11 and 13).

Per grid map frame: the goal (NavGoal, map metric frame) goes to its cell, or,
beyond the grid, to the border goal layer where the ray from the robot leaves
the map; A* with the consistency bias of Eq. 9 runs from the robot cell; the
elastic band (Eqs. 10-12) smooths the path against the current scan points;
the DWA turns the smoothed path's first step into (v, omega).

Exceptions, as §3.2.3 describes them:
- no A* path: "a straightforward path to keep the robot moving ahead until it
  is directly in front of a wall, within two robot lengths" (ahead: toward the
  goal, i.e. up the road-aligned map);
- "truly stuck": blocked (no path and a wall ahead, or no safe arc in the
  dynamic window) for ``stuck_time_s`` without ``stuck_progress_m`` of
  odometry progress -> spin 360 degrees;
- NavGoal.stop (destination reached) -> zero command.

Moving obstacles (beyond the paper): the scan endpoints are tracked across
frames in the odometry frame (``obstacle_tracker.py``); confirmed moving
tracks leave the static obstacle set and reach the DWA as circles at constant
velocity, which it checks its stopping trajectories against (passive safety,
see ``dwa.py``). The elastic band still sees every current scan point.

Modes (``PlanDebug.mode``): "path" (A* path followed); "avoid" (the smoothed
path bends more than ``avoid_deviation_m`` off the straight line to its end
and a scan point blocks that line); "yield" (the DWA refused a better command
for a moving obstacle and chose one of at most ``yield_speed_mps``: the robot
waits for it to pass, which is not being stuck); "no_path_straight", "spin",
"stop".

State between frames is a ``PlannerState`` the caller passes in and gets
back. The previous path lives in it in the odometry frame (world-aligned axes,
origin where odometry started), so it follows the grid as it shifts and turns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy import ndimage

from beobot_drake.messages import Immutable, MotorCommand, Odometry
from beobot_drake.navigation.astar import biased_cost, search
from beobot_drake.navigation.dwa import NO_MOVERS, DwaResult, DynamicWindow, MovingObstacles, wrap
from beobot_drake.navigation.elastic_band import smooth
from beobot_drake.navigation.local_map import OCCUPIED, LocalMap
from beobot_drake.navigation.nav_goal import NavGoal
from beobot_drake.navigation.obstacle_tracker import ObstacleTracker, Tracks
from beobot_drake.navigation.planner_config import PlannerConfig

MODES = ("path", "avoid", "yield", "no_path_straight", "spin", "stop")


def _empty(cols: int) -> np.ndarray:
    return np.zeros((0, cols))


def map_to_odometry(local_map: LocalMap, points: np.ndarray,
                    odometry: Odometry | None) -> np.ndarray:
    """Map metric points (K, 2) -> odometry frame (world-aligned axes); no odometry: (0, 0)."""
    c, s = math.cos(local_map.frame_heading), math.sin(local_map.frame_heading)
    x0, y0 = (odometry.x, odometry.y) if odometry is not None else (0.0, 0.0)
    return np.stack([x0 + c * points[:, 0] - s * points[:, 1],
                     y0 + s * points[:, 0] + c * points[:, 1]], axis=1)


def scan_pose(local_map: LocalMap, odometry: Odometry) -> tuple[float, float, float]:
    """Robot (x, y, heading) in the odometry frame at the scan time ``local_map.stamp``.

    The odometry reading is extrapolated over the stamp difference with its
    own v and omega (odometry runs at 15 Hz, the scan at 20 Hz).
    """
    dt = local_map.stamp - odometry.stamp
    mid = odometry.heading + 0.5 * odometry.omega * dt
    return (odometry.x + odometry.v * dt * math.cos(mid),
            odometry.y + odometry.v * dt * math.sin(mid),
            odometry.heading + odometry.omega * dt)


def odometry_to_cells(local_map: LocalMap, world: np.ndarray,
                      odometry: Odometry | None) -> np.ndarray | None:
    """Odometry-frame points (K, 2) -> fractional (row, col) of this map; None if empty."""
    if len(world) == 0:
        return None
    c, s = math.cos(local_map.frame_heading), math.sin(local_map.frame_heading)
    x0, y0 = (odometry.x, odometry.y) if odometry is not None else (0.0, 0.0)
    dx, dy = world[:, 0] - x0, world[:, 1] - y0
    f, lat = c * dx + s * dy, -s * dx + c * dy
    return np.stack([local_map.robot_row - (f + local_map.offset[0]) / local_map.cell,
                     local_map.robot_col - (lat + local_map.offset[1]) / local_map.cell],
                    axis=1)


@dataclass(frozen=True)
class PlannerState(Immutable):
    """What the planner remembers between frames (small and read-only).

    ``previous_path`` is the last A* path (K, 2) in the odometry frame;
    ``command`` the last (v, omega) sent; ``progress_t``/``progress_d`` the time
    and odometry distance of the last progress reference; ``spin_left`` the
    angle (rad) still to turn in a spin and ``spin_heading`` the absolute
    heading at the last spin step; ``tracks`` the scan obstacle tracks.
    """

    previous_path: np.ndarray = field(default_factory=lambda: _empty(2), repr=False)
    command: tuple[float, float] = (0.0, 0.0)
    progress_t: float = math.nan
    progress_d: float = 0.0
    spin_left: float = 0.0
    spin_heading: float = 0.0
    tracks: Tracks = field(default_factory=Tracks)


@dataclass(frozen=True)
class PlanDebug(Immutable):
    """One frame's intermediate results, for the Fig. 11/13 views.

    ``astar_path`` (K, 2) int cells; ``smoothed`` (N, 2) and ``arc`` (T, 3) in
    the map metric frame (f, l[, yaw]); ``f_map`` is F of Eq. 9; ``mode`` one of
    ``MODES``; ``dwa_kind`` the DWA outcome ("window", "rotate", "stop", or ""
    when the DWA did not run); ``movers`` the moving obstacles the DWA saw;
    ``corridor`` the road corridor A* weighed (NavGoal.corridor), or None.
    """

    mode: str
    astar_path: np.ndarray = field(repr=False)
    smoothed: np.ndarray = field(repr=False)
    arc: np.ndarray = field(repr=False)
    f_map: np.ndarray | None = field(default=None, repr=False)
    goal_cell: tuple[int, int] | None = None
    target_heading: float = 0.0
    target_speed: float = 0.0
    dwa_kind: str = ""
    movers: MovingObstacles = field(default=NO_MOVERS, repr=False)
    corridor: tuple[float, float] | None = None


class PathPlanner:
    """A* + elastic band + DWA with the §3.2.3 fallbacks (see module doc)."""

    def __init__(self, config: PlannerConfig) -> None:
        if not 0.0 <= config.corridor_cost < OCCUPIED:
            # At 1 the cells outside the road would be walls: no edges into them.
            raise ValueError(f"navigation.planner.corridor_cost: must be in [0, 1), got "
                             f"{config.corridor_cost!r}")
        self.config = config
        self.dwa = DynamicWindow(config.robot, config.dwa)
        self.tracker = ObstacleTracker(config.tracker)

    def plan(self, local_map: LocalMap, goal: NavGoal, odometry: Odometry | None,
             state: PlannerState) -> tuple[MotorCommand, PlannerState, PlanDebug]:
        """One frame: the command (stamped with the map's stamp), new state, debug."""
        cfg = self.config
        t = local_map.stamp
        dist = odometry.distance if odometry is not None else 0.0
        heading_abs = local_map.frame_heading + local_map.robot_heading
        if goal.stop:
            state = replace(state, command=(0.0, 0.0), progress_t=t, progress_d=dist,
                            spin_left=0.0)
            return (MotorCommand(t, 0.0, 0.0), state,
                    PlanDebug("stop", _empty(2).astype(int), _empty(2), _empty(3)))
        if not (state.progress_t <= t) or dist - state.progress_d >= cfg.stuck_progress_m:
            state = replace(state, progress_t=t, progress_d=dist)
        obstacles = np.asarray(local_map.obstacles, dtype=float).reshape(-1, 2)
        obstacles = obstacles[np.isfinite(obstacles).all(axis=1)]
        motion = self._motion(odometry, state)
        tracks, movers, static = self._track(local_map, odometry, state.tracks, obstacles)
        state = replace(state, tracks=tracks)

        if state.spin_left > 0.0:
            left = state.spin_left - abs(float(wrap(heading_abs - state.spin_heading)))
            if left > 0.0:
                state = replace(state, spin_left=left, spin_heading=heading_abs)
                return self._spin(t, local_map, static, movers, motion, state)
            state = replace(state, spin_left=0.0, progress_t=t, progress_d=dist)

        prev = odometry_to_cells(local_map, state.previous_path, odometry)
        f_map = biased_cost(local_map.occupancy, local_map.cost, prev, cfg.astar)
        if goal.corridor is not None and cfg.corridor_cost > 0.0:
            f_map = _off_road_cost(local_map, f_map, goal.corridor, cfg.corridor_cost)
        start = (local_map.robot_row, local_map.robot_col)
        goal_cell = self._goal_cell(local_map, goal.goal)
        result = search(f_map, start, goal_cell) if goal_cell is not None else None
        if result is not None and result.found:
            mode = "path"
            points = local_map.cell_center(result.path[:, 0], result.path[:, 1])
            points[0] = 0.0  # the band starts at the robot itself, not its cell centre
            half = 0.5 * max(cfg.robot.length, cfg.robot.width)
            smoothed = smooth(points, obstacles, local_map.cell, half, cfg.elastic_band)
            stored = map_to_odometry(local_map, points, odometry)
            astar_path = result.path
        else:
            mode = "no_path_straight"
            smoothed = self._straight_path(local_map, obstacles,
                                           math.atan2(goal.goal[1], goal.goal[0]))
            stored = _empty(2)
            astar_path = _empty(2).astype(int)

        target_heading, length = self._first_step(smoothed, local_map.robot_heading)
        speed = min(goal.speed, math.sqrt(2.0 * cfg.approach_decel * length))
        res = self.dwa.choose(static, *motion, local_map.robot_heading, target_heading,
                              speed, movers)
        if mode == "path" and self._avoiding(smoothed, obstacles):
            mode = "avoid"
        if res.yielded and res.v <= cfg.yield_speed_mps:
            mode = "yield"
        blocked = mode != "yield" and (res.kind != "window" or (
            mode == "no_path_straight" and length < local_map.cell))
        state = replace(state, previous_path=stored)
        if not blocked:
            state = replace(state, progress_t=t, progress_d=dist)
        elif t - state.progress_t >= cfg.stuck_time_s:
            state = replace(state, spin_left=2.0 * math.pi, spin_heading=heading_abs)
            return self._spin(t, local_map, static, movers, motion, state, f_map, astar_path,
                              smoothed)
        state = replace(state, command=(res.v, res.omega))
        debug = PlanDebug(mode, astar_path, smoothed, res.arc, f_map, goal_cell,
                          target_heading, speed, res.kind, movers,
                          goal.corridor if cfg.corridor_cost > 0.0 else None)
        return MotorCommand(t, res.v, res.omega), state, debug

    # ---- pieces -------------------------------------------------------------
    @staticmethod
    def _motion(odometry: Odometry | None,
                state: PlannerState) -> tuple[float, float, tuple[float, float]]:
        """(v0, omega0, previous command) for the DWA; at rest without odometry."""
        if odometry is None:
            return 0.0, 0.0, state.command
        return odometry.v, odometry.omega, state.command

    def _track(self, local_map: LocalMap, odometry: Odometry | None, tracks: Tracks,
               obstacles: np.ndarray) -> tuple[Tracks, MovingObstacles, np.ndarray]:
        """(new tracks, moving obstacles in the map frame, the static scan points).

        The scan points go to the odometry frame with the robot pose at the
        scan time: the tracks then move only as the obstacles do. Without
        odometry the robot's own motion cannot be removed, so nothing is
        tracked.
        """
        if odometry is None:
            return Tracks(), NO_MOVERS, obstacles
        x, y, heading = scan_pose(local_map, odometry)
        # Map axes -> odometry axes: the scan points were turned by robot_heading into the map.
        rot = heading - local_map.robot_heading
        c, s = math.cos(rot), math.sin(rot)
        world = np.stack([x + c * obstacles[:, 0] - s * obstacles[:, 1],
                          y + s * obstacles[:, 0] + c * obstacles[:, 1]], axis=1)
        tracks, labels = self.tracker.update(tracks, world, (x, y), local_map.stamp)
        moving = tracks.moving(self.config.tracker)
        static = obstacles[~np.isin(labels, moving)]
        rel, vel = tracks.pos[moving] - [x, y], tracks.vel[moving]
        movers = MovingObstacles(
            centre=np.stack([c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]], 1),
            velocity=np.stack([c * vel[:, 0] + s * vel[:, 1], -s * vel[:, 0] + c * vel[:, 1]], 1),
            radius=np.maximum(tracks.radius[moving], self.config.tracker.min_radius_m))
        return tracks, movers, static

    def _avoiding(self, path: np.ndarray, obstacles: np.ndarray) -> bool:
        """Does ``path`` bend around obstacles: off its chord by over ``avoid_deviation_m``,
        with a scan point in the robot-wide corridor along the chord?"""
        if len(path) < 3 or _deviation(path) <= self.config.avoid_deviation_m:
            return False
        d = path[-1] - path[0]
        length = math.hypot(d[0], d[1])
        if length < 1e-9:
            return True
        rel = obstacles - path[0]
        along = (d[0] * rel[:, 0] + d[1] * rel[:, 1]) / length
        side = (d[0] * rel[:, 1] - d[1] * rel[:, 0]) / length
        half = 0.5 * self.config.robot.width
        return bool(np.any((along > 0.0) & (along < length) & (np.abs(side) < half)))

    def _spin(self, t: float, local_map: LocalMap, obstacles: np.ndarray,
              movers: MovingObstacles, motion: tuple[float, float, tuple[float, float]],
              state: PlannerState, f_map: np.ndarray | None = None,
              astar_path: np.ndarray | None = None,
              smoothed: np.ndarray | None = None) -> tuple[MotorCommand, PlannerState, PlanDebug]:
        """The exploratory 360-degree spin (§3.2.3), paused while turning is unsafe."""
        heading = local_map.robot_heading
        res: DwaResult = self.dwa.evaluate(obstacles, *motion, heading,
                                           (0.0, self.config.spin_rate), "rotate", movers)
        if not res.safe:
            res = self.dwa.evaluate(obstacles, *motion, heading, (0.0, 0.0), "stop", movers)
        state = replace(state, command=(res.v, res.omega))
        debug = PlanDebug("spin", _empty(2).astype(int) if astar_path is None else astar_path,
                          _empty(2) if smoothed is None else smoothed, res.arc, f_map, None,
                          heading, 0.0, res.kind, movers)
        return MotorCommand(t, res.v, res.omega), state, debug

    @staticmethod
    def _goal_cell(local_map: LocalMap, goal: tuple[float, float]) -> tuple[int, int] | None:
        """Goal cell; beyond the grid, on the border goal layer along the robot-goal ray.

        A fully occupied goal cell moves to the nearest cell that is not; None
        if there is none.
        """
        rows, cols = local_map.occupancy.shape
        r0, c0 = float(local_map.robot_row), float(local_map.robot_col)
        r = local_map.robot_row - (goal[0] + local_map.offset[0]) / local_map.cell
        c = local_map.robot_col - (goal[1] + local_map.offset[1]) / local_map.cell
        scale = 1.0
        for p, p0, hi in ((r, r0, rows - 1), (c, c0, cols - 1)):
            if p < -0.5 or p > hi + 0.5:
                bound = 0.0 if p < 0 else float(hi)
                scale = min(scale, (bound - p0) / (p - p0))
        cell = (int(np.clip(round(r0 + scale * (r - r0)), 0, rows - 1)),
                int(np.clip(round(c0 + scale * (c - c0)), 0, cols - 1)))
        occupied = local_map.occupancy >= OCCUPIED
        if not occupied[cell]:
            return cell
        if occupied.all():
            return None
        _, (ir, ic) = ndimage.distance_transform_edt(occupied, return_indices=True)
        return int(ir[cell]), int(ic[cell])

    def _straight_path(self, local_map: LocalMap, obstacles: np.ndarray,
                       direction: float) -> np.ndarray:
        """Straight toward ``direction`` (the goal's) until ``wall_stop_m`` from the wall ahead.

        "Ahead" is the goal direction, normally the map's (road-aligned) up
        axis, so the robot closes in on the dead end the goal lies behind.
        """
        cfg = self.config
        c, s = math.cos(direction), math.sin(direction)
        ahead = c * obstacles[:, 0] + s * obstacles[:, 1]
        side = -s * obstacles[:, 0] + c * obstacles[:, 1]
        half = 0.5 * cfg.robot.width
        hits = ahead[(ahead > 0.0) & (np.abs(side) <= half)]
        wall = float(hits.min()) if len(hits) else math.inf
        rows, cols = local_map.occupancy.shape
        span = local_map.cell * math.hypot(rows, cols)
        length = max(0.0, min(wall - cfg.wall_stop_m, span))
        s_grid = np.arange(0.0, length + 1e-9, local_map.cell)
        points = np.stack([s_grid * c, s_grid * s], axis=1)
        rc = local_map.cell_of(points)
        inside = (rc[:, 0] >= 0) & (rc[:, 0] < rows) & (rc[:, 1] >= 0) & (rc[:, 1] < cols)
        # Keep the leading run inside the grid (the robot's own point always is).
        n = int(np.argmin(inside)) if not inside.all() else len(points)
        return points[:max(n, 1)]

    def _first_step(self, path: np.ndarray, heading: float) -> tuple[float, float]:
        """(target heading, path length): the heading toward the path's first step.

        The first step is the point ``lookahead_m`` along the path (or its end);
        a path shorter than that holds the current heading when it ends within
        a few centimetres of the robot.
        """
        if len(path) < 2:
            return heading, 0.0
        seg = np.hypot(*np.diff(path, axis=0).T)
        arc = np.concatenate([[0.0], np.cumsum(seg)])
        k = int(np.searchsorted(arc, self.config.lookahead_m))
        point = path[min(k, len(path) - 1)]
        if math.hypot(point[0], point[1]) < 0.05:
            return heading, float(arc[-1])
        return math.atan2(point[1], point[0]), float(arc[-1])


def _off_road_cost(local_map: LocalMap, f_map: np.ndarray, corridor: tuple[float, float],
                   cost: float) -> np.ndarray:
    """``f_map`` with the free cells outside the road corridor raised to ``cost``."""
    centre, half = corridor
    cols = np.arange(f_map.shape[1])
    lat = local_map.cell_center(np.zeros_like(cols), cols)[:, 1]
    outside = np.abs(lat - centre) > half
    out = f_map.copy()
    off = out[:, outside]
    out[:, outside] = np.where(off >= OCCUPIED, off, np.maximum(off, cost))
    return out


def _deviation(path: np.ndarray) -> float:
    """Largest distance (m) of ``path`` (N, 2) from the straight line from its start to its end."""
    if len(path) < 3:
        return 0.0
    d = path[-1] - path[0]
    norm = math.hypot(d[0], d[1])
    if norm < 1e-9:
        return float(np.max(np.hypot(*(path - path[0]).T)))
    rel = path - path[0]
    return float(np.max(np.abs(d[0] * rel[:, 1] - d[1] * rel[:, 0])) / norm)
