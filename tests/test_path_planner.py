"""PathPlanner (§3.2.3): goal layer, stop, no-path straight run, stuck spin, bias across
grid shifts, a short closed-loop drive, moving obstacles, and the Drake system."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from beobot_drake.analysis.map_figure import draw_layers, draw_local_map, save_frames
from beobot_drake.messages import MotorCommand, Odometry
from beobot_drake.navigation.local_map import LocalMap
from beobot_drake.navigation.nav_goal import NavGoal
from beobot_drake.navigation.path_planner import PathPlanner, PlannerState
from beobot_drake.navigation.planner_config import PlannerConfig, TrackerConfig
from beobot_drake.systems.path_planner import PathPlannerSystem
from beobot_drake.timing_config import Latency, Timing

CELL = 0.15
CFG = PlannerConfig()


def local_map(occ: np.ndarray, stamp: float = 0.0, heading: float = 0.0,
              offset: tuple[float, float] = (0.0, 0.0)) -> LocalMap:
    """A 64 x 64 map with the robot in (48, 32); the scan points are the occupied cells."""
    occ = np.asarray(occ, dtype=np.float32)
    cost = np.where(occ < 0, 0.99, occ).astype(np.float32)
    proto = LocalMap(stamp, occ, cost, CELL, 48, 32, 0.0, heading, offset, np.zeros((0, 2)))
    r, c = np.nonzero(occ >= 1.0)
    return LocalMap(stamp, occ, cost, CELL, 48, 32, 0.0, heading, offset,
                    proto.cell_center(r, c).reshape(-1, 2))


def odom(t: float = 0.0, x: float = 0.0, y: float = 0.0, heading: float = 0.0,
         distance: float = 0.0, v: float = 0.0, omega: float = 0.0) -> Odometry:
    return Odometry(t, heading, distance, x, y, v, omega)


def goal(f: float = 7.2, lat: float = 0.0, **kw) -> NavGoal:
    return NavGoal(0.0, 0.0, (f, lat), kw.pop("speed", 0.85), **kw)


def free() -> np.ndarray:
    return np.zeros((64, 64), np.float32)


def test_stop_gives_a_zero_command_stamped_with_the_map():
    cmd, state, debug = PathPlanner(CFG).plan(local_map(free(), stamp=2.5), goal(stop=True),
                                              odom(v=0.5), PlannerState())
    assert cmd == MotorCommand(2.5, 0.0, 0.0) and debug.mode == "stop"
    assert state.command == (0.0, 0.0)


@pytest.mark.parametrize("target, cell", [((20.0, 5.0), (0, 20)), ((0.0, 30.0), (48, 0)),
                                          ((3.0, -1.5), (28, 42)), ((-30.0, 0.0), (63, 32))])
def test_goal_goes_to_its_cell_or_the_border_goal_layer(target, cell):
    _, _, debug = PathPlanner(CFG).plan(local_map(free()), goal(*target), odom(),
                                        PlannerState())
    assert debug.goal_cell == cell
    assert debug.mode == "path" and tuple(debug.astar_path[-1]) == cell


def test_open_space_path_heads_for_the_goal():
    planner, state = PathPlanner(CFG), PlannerState()
    cmd, state, debug = planner.plan(local_map(free()), goal(), odom(), state)
    assert debug.mode == "path" and debug.dwa_kind == "window"
    assert 0.0 < cmd.v <= 0.26 and abs(cmd.omega) < 0.1  # from rest: the window's a * tau
    assert np.array_equal(debug.smoothed[0], [0.0, 0.0])
    left = planner.plan(local_map(free()), goal(3.0, 3.0), odom(v=0.5), state)[0]
    assert left.omega > 0.3


def test_no_path_goes_straight_to_two_robot_lengths_from_the_wall():
    occ = free()
    occ[20, :] = 1.0  # a wall across the whole map, 28 cells = 4.2 m ahead
    planner = PathPlanner(CFG)
    cmd, _, debug = planner.plan(local_map(occ), goal(), odom(v=0.5), PlannerState())
    assert debug.mode == "no_path_straight" and len(debug.astar_path) == 0
    end = debug.smoothed[-1]
    assert abs(end[1]) < 1e-9 and end[0] == pytest.approx(28 * CELL - CFG.wall_stop_m, abs=CELL)
    assert cmd.v > 0.3
    occ = free()
    occ[41, :] = 1.0  # 1.05 m ahead: already within two robot lengths
    cmd, _, debug = planner.plan(local_map(occ), goal(), odom(v=0.3), PlannerState())
    assert debug.mode == "no_path_straight" and debug.target_speed == 0.0
    assert cmd.v < 0.1


def boxed_in() -> np.ndarray:
    occ = free()
    occ[44, 28:37] = occ[52, 28:37] = 1.0
    occ[44:53, 28] = occ[44:53, 36] = 1.0
    return occ


def test_boxed_in_robot_spins_360_degrees_after_being_stuck():
    planner, state = PathPlanner(CFG), PlannerState()
    modes, t, heading = [], 0.0, 0.0
    while t < 15.0:
        cmd, state, debug = planner.plan(local_map(boxed_in(), stamp=t, heading=heading),
                                         goal(), odom(t, heading=heading), state)
        modes.append(debug.mode)
        if debug.mode == "spin":
            assert cmd.v == 0.0 and cmd.omega == CFG.spin_rate
            heading += cmd.omega * 0.05  # the robot turns as commanded
        t += 0.05
    first = modes.index("spin")
    assert first * 0.05 == pytest.approx(CFG.stuck_time_s, abs=0.06)
    assert set(modes[:first]) == {"no_path_straight"}
    spin = modes[first:].index("no_path_straight")  # the spin ends after 360 degrees
    assert spin * 0.05 * CFG.spin_rate == pytest.approx(2 * math.pi, abs=0.05)


def _boxed_in_modes(seconds: float, creep_mps: float) -> tuple[list[str], PlannerState]:
    """The planner's mode per 20 Hz frame while boxed in and creeping at ``creep_mps``."""
    planner, state, modes = PathPlanner(CFG), PlannerState(), []
    for k in range(round(seconds / 0.05)):
        _, state, debug = planner.plan(local_map(boxed_in(), stamp=0.05 * k), goal(),
                                       odom(0.05 * k, distance=creep_mps * 0.05 * k), state)
        modes.append(debug.mode)
    return modes, state


def test_progress_resets_the_stuck_timer():
    # Blocked for 2 s longer than stuck_time_s, but creeping at 0.1 m/s: the
    # stuck_progress_m (0.15 m) of progress is made every 1.5 s, so the timer
    # restarts before it runs out and the robot never spins.
    seconds = CFG.stuck_time_s + 2.0
    creeping, state = _boxed_in_modes(seconds, creep_mps=0.1)
    assert set(creeping) == {"no_path_straight"}
    last_frame = seconds - 0.05
    assert last_frame - state.progress_t < CFG.stuck_progress_m / 0.1 + 1e-9  # reset lately
    # The same blockage without the progress is stuck: it spins once the timer runs out.
    standing, _ = _boxed_in_modes(seconds, creep_mps=0.0)
    assert standing.index("spin") * 0.05 == pytest.approx(CFG.stuck_time_s, abs=0.06)


def test_previous_path_follows_the_robot_across_grid_shifts():
    """The Eq. 9 corridor of the previous path moves one column when the robot moves one
    cell to the left (odometry y += 0.15 m), as the grid map shifts under it."""
    planner = PathPlanner(CFG)
    _, state, first = planner.plan(local_map(free()), goal(), odom(), PlannerState())
    assert np.all(first.astar_path[:, 1] == 32)
    _, _, second = planner.plan(local_map(free()), goal(), odom(y=CELL), state)
    f = second.f_map
    assert np.all(f[5:40, 33] < 0.05) and np.all(f[5:40, 32] > 0.6)


def drive(scene, seconds: float, config: PlannerConfig = CFG):
    """Closed loop: the planner at 20 Hz on a kinematic plant with the motor lag and the
    execution delay (1 ms steps), from rest at the origin heading +x.

    ``scene(t)`` gives the world points (N, 2) at time t. Each frame's local map
    holds the points within 6 m, in beam order (by bearing from the robot),
    marked occupied in D. Odometry is exact. Returns the plant's (t, x, y, yaw,
    v) per 1 ms step (K, 5) and the planner mode per frame.
    """
    planner, state = PathPlanner(config), PlannerState()
    b, tau, acc = CFG.robot.half_track, CFG.robot.motor_time_constant, CFG.robot.max_wheel_accel
    x = y = th = wl = wr = dist = 0.0
    pending, active, path, modes = [], (0.0, 0.0), [], []
    for k in range(int(round(seconds / 0.05))):
        t = 0.05 * k
        rel = scene(t) - [x, y]
        rel = rel[np.hypot(rel[:, 0], rel[:, 1]) < 6.0]
        rel = rel[np.argsort(np.arctan2(rel[:, 1], rel[:, 0]), kind="stable")]
        cell = np.round(np.array([x, y]) / CELL)
        off = (x - cell[0] * CELL, y - cell[1] * CELL)
        occ = free()
        rc = np.rint([48, 32] - (rel + off) / CELL).astype(int)
        ok = np.all((rc >= 0) & (rc < 64), axis=1)
        occ[rc[ok, 0], rc[ok, 1]] = 1.0
        lm = LocalMap(t, occ, occ.copy(), CELL, 48, 32, 0.0, th, off, rel)
        v, om = 0.5 * (wl + wr), (wr - wl) / (2 * b)
        cmd, state, debug = planner.plan(lm, goal(7.2, -y), odom(t, x, y, th, dist, v, om),
                                         state)
        modes.append(debug.mode)
        pending.append((t + CFG.dwa.execution_delay_s, (cmd.v, cmd.omega)))
        for j in range(50):
            if pending and pending[0][0] <= t + j * 1e-3:
                active = pending.pop(0)[1]
            tl, tr = active[0] - active[1] * b, active[0] + active[1] * b
            wl += np.clip((tl - wl) / tau, -acc, acc) * 1e-3
            wr += np.clip((tr - wr) / tau, -acc, acc) * 1e-3
            v, om = 0.5 * (wl + wr), (wr - wl) / (2 * b)
            x, y, th = x + v * math.cos(th) * 1e-3, y + v * math.sin(th) * 1e-3, th + om * 1e-3
            dist += abs(v) * 1e-3
            path.append((t + (j + 1) * 1e-3, x, y, th, v))
    return np.array(path), modes


def footprint_gap(path: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Per plant step, the gap (m) from the 60 cm square footprint to ``points`` (N, 2)."""
    c, s = np.cos(path[:, 3:4]), np.sin(path[:, 3:4])
    dx, dy = points[None, :, 0] - path[:, 1:2], points[None, :, 1] - path[:, 2:3]
    u, w = c * dx + s * dy, -s * dx + c * dy
    return np.hypot(np.maximum(np.abs(u) - 0.3, 0), np.maximum(np.abs(w) - 0.3, 0)).min(axis=1)


def test_closed_loop_drive_past_obstacles_without_touching_them():
    """Five seconds in a corridor with a person-sized post."""
    walls = np.r_[np.c_[np.arange(-3, 12, 0.03), np.full(500, 1.2)],
                  np.c_[np.arange(-3, 12, 0.03), np.full(500, -1.2)]]
    a = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    world = np.r_[walls, np.c_[2.5 + 0.25 * np.cos(a), 0.2 + 0.25 * np.sin(a)]]
    path, modes = drive(lambda t: world, 5.0)
    x = path[::50, 1]  # at each frame's start
    assert footprint_gap(path, world).min() > 0.05 and path[-1, 1] > 3.0
    # It bends around the obstacle ("avoid") until past it, then follows the path.
    assert set(modes) == {"path", "avoid"}
    assert all(m == "avoid" for px, m in zip(x, modes, strict=True) if px < 1.5)
    assert all(m == "path" for px, m in zip(x, modes, strict=True) if px > 2.5)


def walker_arc(t: float, robot_xy: np.ndarray, start=(5.5, 0.15), velocity=(-1.3, 0.0),
               radius: float = 0.25) -> np.ndarray:
    """The near half of a walker's circle at time t, as a scan from ``robot_xy`` sees it."""
    centre = np.asarray(start) + t * np.asarray(velocity)
    d = robot_xy - centre
    a = math.atan2(d[1], d[0]) + np.linspace(-1.2, 1.2, 15)
    return centre + radius * np.c_[np.cos(a), np.sin(a)]


def test_tracks_remove_the_robots_own_motion():
    """Driving a curve on a road turned 0.2 rad, with odometry 30 ms older than the scan:
    the walker's velocity comes out in the map frame, the post stands still."""
    planner, state = PathPlanner(CFG), PlannerState()
    v, om, fh = 0.6, 0.3, 0.2
    post = np.array([3.0, -1.0])
    ring = np.linspace(0, 2 * np.pi, 20, endpoint=False)

    def pose(t):
        h = fh + om * t
        return (v / om * (math.sin(h) - math.sin(fh)), -v / om * (math.cos(h) - math.cos(fh)), h)

    for k in range(31):
        t = 0.05 * k
        x, y, h = pose(t)
        pts = np.r_[walker_arc(t, np.array([x, y]), velocity=(-1.2, 0.3)),
                    post + 0.15 * np.c_[np.cos(ring), np.sin(ring)]]
        c, s = math.cos(fh), math.sin(fh)
        rel = pts - [x, y]
        obs = np.c_[c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1]]
        obs = obs[np.argsort(np.arctan2(obs[:, 1], obs[:, 0]))]
        lm = LocalMap(t, free(), free(), CELL, 48, 32, fh, h - fh, (0.0, 0.0), obs)
        xo, yo, ho = pose(t - 0.03)
        _, state, debug = planner.plan(lm, goal(), odom(t - 0.03, xo, yo, ho, 0.0, v, om),
                                       state)
    movers = debug.movers
    assert len(movers) == 1
    c, s = math.cos(fh), math.sin(fh)
    assert movers.velocity[0] == pytest.approx([c * -1.2 + s * 0.3, -s * -1.2 + c * 0.3],
                                               abs=0.12)
    assert movers.radius[0] >= CFG.tracker.min_radius_m


def test_planner_yields_to_a_head_on_walker_and_goes_on():
    """A walker who never steps aside comes head-on at 1.3 m/s. The robot must not drive
    into them (contact while moving at them); a static-only planner does."""
    def run(config):
        path, modes = drive(lambda t: walker_arc(t, np.zeros(2)), 6.0, config)
        centre = np.array([5.5, 0.15]) + path[:, :1] * [-1.3, 0.0]
        c, s = np.cos(path[:, 3]), np.sin(path[:, 3])
        dx, dy = centre[:, 0] - path[:, 1], centre[:, 1] - path[:, 2]
        u, w = c * dx + s * dy, -s * dx + c * dy
        touch = np.hypot(np.maximum(np.abs(u) - 0.3, 0), np.maximum(np.abs(w) - 0.3, 0)) < 0.25
        onset = touch & ~np.r_[False, touch[:-1]]
        at_fault = onset & (path[:, 4] > 0.05) & (u > 0.0)
        return path, modes, at_fault

    blind = PlannerConfig(tracker=TrackerConfig(max_range_m=0.0))  # nothing is tracked
    _, modes, at_fault = run(blind)
    assert at_fault.any() and "yield" not in modes
    path, modes, at_fault = run(CFG)
    assert not at_fault.any()
    assert "yield" in modes and modes[-1] in ("path", "avoid")
    assert path[-1, 4] > 0.3 and path[-1, 1] > 1.0  # under way again once it has passed


# ---- the Drake system ----------------------------------------------------------------
def test_system_publishes_commands_and_keeps_the_debug():
    system = PathPlannerSystem(config=CFG, timing=Timing(period=0.05,
                                                         latency=Latency(mean=0.012)))
    assert system.get_name() == "path_planner"
    ctx = system.CreateDefaultContext()
    sim = Simulator(system, ctx)
    sim.AdvanceTo(0.02)  # no map, no goal yet: zero command
    out = system.GetOutputPort("motor_command").Eval(ctx)
    assert (out.v, out.omega) == (0.0, 0.0) and system.debug(ctx) is None
    system.GetInputPort("local_map").FixValue(ctx, local_map(free(), stamp=0.04))
    system.GetInputPort("nav_goal").FixValue(ctx, goal(3.0, 3.0))
    sim.AdvanceTo(0.07)
    out = system.GetOutputPort("motor_command").Eval(ctx)
    assert isinstance(out, MotorCommand) and out.stamp == 0.04 and out.v > 0.0
    debug = system.debug(ctx)
    assert debug.mode == "path" and len(debug.astar_path) > 10
    assert system.GetOutputPort("plan_mode").Eval(ctx) == "path"


# ---- the Fig. 11 / Fig. 13 views -------------------------------------------------------
def test_figures_render_and_frames_are_written(tmp_path):
    occ = free()
    occ[30:33, 30:35] = 1.0
    occ[55:, :] = -1.0
    lm = local_map(occ, stamp=1.25)
    _, _, debug = PathPlanner(CFG).plan(lm, goal(), odom(v=0.4), PlannerState())
    assert len(draw_layers(lm, debug.f_map).axes) == 3
    assert len(draw_local_map(lm, debug).axes) == 2
    files = save_frames([(1.25, lm, debug), (1.3, lm, None)], tmp_path / "frames")
    assert len(files) == 2
    for f in files:
        assert f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_detour_around_an_obstacle_stays_on_the_road_side():
    # A 1.2 m wide block 3 m ahead, free space on both sides. Without a corridor A*
    # may pass either side; with the road to the left it passes left, and with the
    # road to the right, right. corridor_cost 0 ignores the corridor.
    occ = free()
    occ[26:30, 28:37] = 1.0  # rows 3-3.3 m ahead, columns l = -0.6 .. +0.6 m

    def side(corridor, cfg=CFG) -> float:
        _, _, debug = PathPlanner(cfg).plan(local_map(occ), goal(corridor=corridor), odom(),
                                            PlannerState())
        assert debug.mode in ("path", "avoid")
        assert debug.corridor == (corridor if cfg.corridor_cost > 0 else None)  # for the figures
        pts = local_map(occ).cell_center(debug.astar_path[:, 0], debug.astar_path[:, 1])
        beside = (pts[:, 0] > 2.8) & (pts[:, 0] < 3.5)
        return float(np.mean(pts[beside, 1]))

    assert side((1.5, 2.0)) > 0.6  # road l = -0.5 .. 3.5 m: the path passes left
    assert side((-1.5, 2.0)) < -0.6
    paper = PlannerConfig(corridor_cost=0.0)
    assert np.sign(side((1.5, 2.0), paper)) == np.sign(side((-1.5, 2.0), paper))


@pytest.mark.parametrize("bad", [-0.1, 1.0, float("nan")])
def test_corridor_cost_must_leave_the_cells_passable(bad):
    with pytest.raises(ValueError, match="corridor_cost"):
        PathPlanner(PlannerConfig(corridor_cost=bad))
