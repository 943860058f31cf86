"""Dynamic window approach (§3.2.3): window, motion model, collision safety, moving obstacles.

Safety is checked against an independent simulation: a plain fine-step Euler
integration of the drive (rate-clipped first-order wheel lag, execution delay)
and a direct point-in-square test of the footprint at every step.
"""

import math

import numpy as np
import pytest

from beobot_drake.navigation.dwa import DynamicWindow, MovingObstacles, wrap
from beobot_drake.navigation.planner_config import DwaConfig, RobotConfig

ROBOT = RobotConfig()
CFG = DwaConfig()
DT = 0.004


def euler(v0, w0, previous, commands, heading0, t_end, dt=DT, brake=False):
    """Fine Euler poses (C, n, 3) of each command; ``previous`` acts for the execution delay.

    With ``brake`` the command acts for ``commit_s`` only, then the wheels brake to rest.
    """
    b, tau, a, top = (ROBOT.half_track, ROBOT.motor_time_constant, ROBOT.max_wheel_accel,
                      ROBOT.top_speed)
    cmds = np.atleast_2d(np.asarray(commands, dtype=float))

    def targets(v, w):
        left, right = v - w * b, v + w * b
        scale = np.minimum(1.0, top / np.maximum(np.maximum(np.abs(left), np.abs(right)), 1e-12))
        return left * scale, right * scale

    n = len(cmds)
    wl, wr = np.full(n, v0 - w0 * b), np.full(n, v0 + w0 * b)
    x, y, th = np.zeros(n), np.zeros(n), np.full(n, heading0)
    prev_l, prev_r = targets(np.full(n, previous[0]), np.full(n, previous[1]))
    cmd_l, cmd_r = targets(cmds[:, 0], cmds[:, 1])
    out = [np.stack([x, y, th], axis=1)]
    steps = int(round(t_end / dt))
    for k in range(steps):
        t = (k + 0.5) * dt
        tl, tr = (cmd_l, cmd_r) if t >= CFG.execution_delay_s else (prev_l, prev_r)
        if brake and t >= CFG.execution_delay_s + CFG.commit_s:
            tl, tr = 0.0 * cmd_l, 0.0 * cmd_r
        wl = wl + np.clip((tl - wl) / tau, -a, a) * dt
        wr = wr + np.clip((tr - wr) / tau, -a, a) * dt
        v, om = 0.5 * (wl + wr), (wr - wl) / (2 * b)
        x, y, th = x + v * np.cos(th) * dt, y + v * np.sin(th) * dt, th + om * dt
        out.append(np.stack([x, y, th], axis=1))
    return np.stack(out, axis=1)


def hits(poses: np.ndarray, obstacles: np.ndarray, half: float) -> np.ndarray:
    """Per trajectory (C, n, 3): does an obstacle lie inside the square of half side ``half``?"""
    dx = obstacles[None, None, :, 0] - poses[..., None, 0]
    dy = obstacles[None, None, :, 1] - poses[..., None, 1]
    c, s = np.cos(poses[..., None, 2]), np.sin(poses[..., None, 2])
    u, w = c * dx + s * dy, -s * dx + c * dy
    return np.any((np.abs(u) < half) & (np.abs(w) < half), axis=(1, 2))


def random_field(rng: np.random.Generator) -> np.ndarray:
    parts = [rng.uniform([-1.5, -2.0], [3.0, 2.0], (rng.integers(0, 40), 2))]
    for _ in range(rng.integers(1, 9)):
        c, r = rng.uniform([-0.8, -1.8], [2.5, 1.8]), rng.uniform(0.05, 0.4)
        a = rng.uniform(0, 2 * np.pi, rng.integers(8, 40))
        parts.append(np.c_[c[0] + r * np.cos(a), c[1] + r * np.sin(a)])
    if rng.random() < 0.3:  # a wall
        y = rng.uniform(-1.2, 1.2)
        parts.append(np.c_[np.linspace(-1, 3, 150), np.full(150, y)])
    obs = np.concatenate(parts)
    if rng.random() < 0.8:  # mostly nothing touching the robot yet
        obs = obs[np.hypot(obs[:, 0], obs[:, 1]) > 0.55]
    return obs


def test_dwa_never_picks_a_colliding_arc():
    """In 220 random fields the chosen command can always stop without touching anything."""
    rng = np.random.default_rng(7)
    dw = DynamicWindow(ROBOT, CFG)
    t_end = dw.times[-1]
    sample_k = np.rint(dw.times / DT).astype(int)
    kinds = {"window": 0, "rotate": 0, "stop": 0}
    for _ in range(220):
        obs = random_field(rng)
        v0 = rng.uniform(0.0, ROBOT.top_speed)
        w0 = rng.uniform(-1.0, 1.0) * (ROBOT.top_speed - v0) / ROBOT.half_track
        previous = (float(np.clip(v0 + rng.normal(0, 0.1), 0, 0.89)), w0 + rng.normal(0, 0.2))
        heading0 = rng.uniform(-np.pi, np.pi)
        res = dw.choose(obs, v0, w0, previous, heading0, rng.uniform(-np.pi, np.pi),
                        rng.uniform(0.0, 0.89))
        kinds[res.kind] += 1
        held = euler(v0, w0, previous, [(res.v, res.omega)], heading0, t_end)
        stopping = euler(v0, w0, previous, [(res.v, res.omega)], heading0, t_end, brake=True)
        # The returned trajectories are the command's, held and braking.
        assert np.allclose(res.arc[:, :2], held[0, sample_k, :2], atol=0.01)
        assert np.allclose(res.stopping[:, :2], stopping[0, sample_k, :2], atol=0.01)
        if res.safe:
            assert not hits(stopping, obs, ROBOT.length / 2)[0]
        if res.kind != "window":
            # Falling back is only allowed when no command of the window can stop
            # safely (with the DWA's margin, give or take 1 cm of integration error).
            cands = dw.candidates(v0, w0, previous)
            every = euler(v0, w0, previous, cands, heading0, t_end, brake=True)[:, sample_k]
            assert np.all(hits(every, obs, dw.inflated + 0.01))
    assert kinds["window"] >= 100 and kinds["rotate"] + kinds["stop"] >= 10


def test_window_respects_acceleration_speed_and_turn_limits():
    dw = DynamicWindow(ROBOT, CFG)
    span = ROBOT.max_wheel_accel * ROBOT.motor_time_constant
    for v0, w0, prev in [(0.0, 0.0, (0.0, 0.0)), (0.8, 0.1, (0.85, 0.0)),
                         (0.3, -0.8, (0.2, -1.0)), (0.05, 0.0, (0.0, 0.0))]:
        wl, wr = dw.predicted_wheels(v0, w0, prev)
        cmds = dw.candidates(v0, w0, prev)
        left = cmds[:, 0] - cmds[:, 1] * ROBOT.half_track
        right = cmds[:, 0] + cmds[:, 1] * ROBOT.half_track
        assert np.all(cmds[:, 0] >= -1e-12)
        assert np.all(np.abs(cmds[:, 1]) <= CFG.max_omega + 1e-12)
        assert np.all(np.abs(left) <= ROBOT.top_speed + 1e-9)
        assert np.all(np.abs(right) <= ROBOT.top_speed + 1e-9)
        unclipped = np.abs(cmds[:, 1]) < CFG.max_omega - 1e-9
        assert np.all(np.abs(left[unclipped] - wl) <= span + 1e-9)
        assert np.all(np.abs(right[unclipped] - wr) <= span + 1e-9)
        assert len(cmds) >= 20


def test_a_measured_speed_beyond_the_top_speed_commands_at_most_the_top_speed():
    # Odometry glitches report speeds the drive cannot reach; the window then
    # lies wholly beyond the limit and used to be returned unclamped.
    dw = DynamicWindow(ROBOT, CFG)
    none = np.zeros((0, 2))
    for v0, w0 in [(1.5, 0.0), (2.0, 0.0), (1.5, 0.4)]:
        cmds = dw.candidates(v0, w0, (ROBOT.top_speed, 0.0))
        wheels = np.abs(cmds[:, :1] + np.array([[-1.0, 1.0]]) * cmds[:, 1:] * ROBOT.half_track)
        assert np.all(wheels <= ROBOT.top_speed + 1e-9)
        res = dw.choose(none, v0, w0, (ROBOT.top_speed, 0.0), 0.0, 0.0, 0.8)
        assert res.v <= ROBOT.top_speed + 1e-9


def test_predicted_wheels_follow_the_lag_over_the_delay():
    dw = DynamicWindow(ROBOT, CFG)
    for v0, w0, prev in [(0.0, 0.0, (0.89, 0.0)), (0.6, 0.4, (0.0, -1.0))]:
        fine = euler(v0, w0, prev, [prev], 0.0, CFG.execution_delay_s, dt=1e-4)
        wl, wr = dw.predicted_wheels(v0, w0, prev)
        # Recover the final wheel speeds from the last Euler step.
        d = fine[0, -1] - fine[0, -2]
        v = math.hypot(d[0], d[1]) / 1e-4
        assert 0.5 * (wl + wr) == pytest.approx(v, abs=2e-3)
        assert (wr - wl) / (2 * ROBOT.half_track) == pytest.approx(d[2] / 1e-4, abs=1e-2)


def test_free_space_turns_toward_the_target_and_speeds_up():
    dw = DynamicWindow(ROBOT, CFG)
    none = np.zeros((0, 2))
    ahead = dw.choose(none, 0.0, 0.0, (0.0, 0.0), 0.0, 0.0, 0.8)
    assert ahead.kind == "window" and ahead.v > 0.2 and abs(ahead.omega) < 0.05
    left = dw.choose(none, 0.5, 0.0, (0.5, 0.0), 0.0, 0.6, 0.8)
    right = dw.choose(none, 0.5, 0.0, (0.5, 0.0), 0.0, -0.6, 0.8)
    assert left.omega > 0.3 and right.omega < -0.3
    behind = dw.choose(none, 0.0, 0.0, (0.0, 0.0), 0.0, 3.0, 0.8)
    assert behind.v < 0.1 and behind.omega > 0.5  # turn (almost) in place first


class DelayedWheels:
    """A fine (1 ms) Euler plant of the wheels behind the DWA's execution delay.

    Commands sent at time t take effect at t + execution_delay_s; each wheel
    follows its target with the motor time constant and acceleration limit."""

    def __init__(self, v0: float) -> None:
        self.wl = self.wr = v0
        self.x = self.y = self.th = 0.0
        self.target, self.pending = (v0, v0), []

    def speeds(self) -> tuple[float, float]:
        return 0.5 * (self.wl + self.wr), (self.wr - self.wl) / (2 * ROBOT.half_track)

    def command(self, t: float, v: float, omega: float) -> None:
        self.pending.append((t + CFG.execution_delay_s, (v, omega)))

    def advance(self, t: float, on_step) -> None:
        """Advance one 50 ms DWA period from t, calling ``on_step(tj, v)`` every 1 ms."""
        b, tau, a = ROBOT.half_track, ROBOT.motor_time_constant, ROBOT.max_wheel_accel
        for j in range(50):
            tj = t + j * 1e-3
            if self.pending and self.pending[0][0] <= tj:
                v, om = self.pending.pop(0)[1]
                self.target = (v - om * b, v + om * b)
            self.wl += np.clip((self.target[0] - self.wl) / tau, -a, a) * 1e-3
            self.wr += np.clip((self.target[1] - self.wr) / tau, -a, a) * 1e-3
            v, om = self.speeds()
            self.x += v * math.cos(self.th) * 1e-3
            self.y += v * math.sin(self.th) * 1e-3
            self.th += om * 1e-3
            on_step(tj, v)


def drive_at(obstacles: np.ndarray, target_heading: float, seconds: float = 4.0):
    """Closed loop: the DWA at 20 Hz on ``DelayedWheels``.

    Returns the smallest footprint gap to ``obstacles`` (m) and the final speed.
    """
    dw = DynamicWindow(ROBOT, CFG)
    plant = DelayedWheels(0.6)
    sent, gap = (0.6, 0.0), [math.inf]

    def measure(_tj: float, _v: float) -> None:
        c, s = math.cos(plant.th), math.sin(plant.th)
        u = c * (obstacles[:, 0] - plant.x) + s * (obstacles[:, 1] - plant.y)
        w = -s * (obstacles[:, 0] - plant.x) + c * (obstacles[:, 1] - plant.y)
        ex = np.maximum(np.abs(u) - ROBOT.length / 2, 0)
        ey = np.maximum(np.abs(w) - ROBOT.width / 2, 0)
        gap[0] = min(gap[0], float(np.hypot(ex, ey).min()))

    for k in range(int(seconds / 0.05)):
        t = 0.05 * k
        v0, w0 = plant.speeds()
        res = dw.choose(obstacles - [plant.x, plant.y], v0, w0, sent, plant.th,
                        target_heading, 0.85)
        sent = (res.v, res.omega)
        plant.command(t, *sent)
        plant.advance(t, measure)
    return gap[0], plant.speeds()[0]


def test_driving_at_obstacles_never_touches_them():
    a = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    person = np.c_[2.0 + 0.2 * np.cos(a), 0.2 * np.sin(a)]
    for heading in (0.0, -0.35):  # into the person, and beside it as a smoothed path would
        gap, v_end = drive_at(person, heading)
        assert gap > 0.0 and v_end > 0.3  # it gets past
    wall = np.c_[np.full(300, 2.0), np.linspace(-3.0, 3.0, 300)]
    gap, v_end = drive_at(wall, 0.0)
    assert gap > 0.0 and abs(v_end) < 0.05  # it stops short


def test_a_box_stops_the_robot():
    dw = DynamicWindow(ROBOT, CFG)
    a = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    box = np.c_[np.cos(a), np.sin(a)] * 0.36 / np.maximum(np.abs(np.cos(a)),
                                                          np.abs(np.sin(a)))[:, None]
    boxed = dw.choose(box, 0.3, 0.0, (0.3, 0.0), 0.0, 0.0, 0.8)
    assert boxed.kind == "stop" and boxed.v == 0.0 and boxed.omega == 0.0
    assert not boxed.safe


def test_wrap():
    assert wrap(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap(-3 * np.pi / 2) == pytest.approx(np.pi / 2)


def test_a_margin_too_small_for_the_step_is_refused():
    with pytest.raises(ValueError, match="dwa.safety_margin_m = 0.01"):
        DynamicWindow(ROBOT, DwaConfig(safety_margin_m=0.01))


# ---- moving obstacles ------------------------------------------------------------------
def test_moving_contacts_count_only_contacts_the_robot_drives_into():
    dw = DynamicWindow(ROBOT, CFG)

    def walker(x, vx):
        return MovingObstacles(np.array([[x, 0.0]]), np.array([[vx, 0.0]]), np.array([0.3]))

    at_rest = dw.simulate(0.0, 0.0, (0.0, 0.0), [(0.0, 0.0)], 0.0)
    driving = dw.simulate(0.6, 0.0, (0.6, 0.0), [(0.6, 0.0)], 0.0)
    # A walker passing through a standing robot: its fault, not the robot's.
    assert not dw.moving_contacts(at_rest, walker(2.0, -1.5))[0]
    # Driving into a walker coming head-on, or into one standing: the robot's fault.
    assert dw.moving_contacts(driving, walker(2.5, -1.3))[0]
    assert dw.moving_contacts(driving, walker(1.2, 0.0))[0]
    # Overtaken from behind by a faster walker: not the robot's fault.
    assert not dw.moving_contacts(driving, walker(-1.2, 1.6))[0]
    # A walker moving away ahead, faster than the robot, is never reached.
    assert not dw.moving_contacts(driving, walker(1.0, 1.3))[0]
    assert not dw.moving_contacts(driving, MovingObstacles())[0]


def head_on(with_movers: bool, lateral: float = 0.1, seconds: float = 4.0):
    """Closed loop at 20 Hz on a fine Euler plant: a walker comes head-on at 1.3 m/s and
    never steps aside. The DWA sees the walker's outline each frame, and with
    ``with_movers`` its true motion too. Returns the robot's speed at each
    contact it drives into (the collision log's rule) and its final speed."""
    dw = DynamicWindow(ROBOT, CFG)
    ring = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    p0, pv, pr = np.array([4.5, lateral]), np.array([-1.3, 0.0]), 0.25
    plant = DelayedWheels(0.8)
    sent, faults, touching = (0.8, 0.0), [], [False]

    def check_contact(tj: float, v: float) -> None:
        c, s = math.cos(plant.th), math.sin(plant.th)
        pc = p0 + pv * (tj + 1e-3)
        dx, dy = pc[0] - plant.x, pc[1] - plant.y
        u, w = c * dx + s * dy, -s * dx + c * dy
        inside = math.hypot(max(abs(u) - 0.3, 0.0), max(abs(w) - 0.3, 0.0)) < pr
        if inside and not touching[0] and abs(v) > 0.05 and v * u > 0.0:
            faults.append(abs(v))
        touching[0] = inside

    for k in range(int(seconds / 0.05)):
        t = 0.05 * k
        centre = p0 + pv * t
        outline = centre + pr * np.c_[np.cos(ring), np.sin(ring)]
        movers = (MovingObstacles((centre - [plant.x, plant.y])[None], pv[None],
                                  np.array([0.3])) if with_movers else MovingObstacles())
        v0, w0 = plant.speeds()
        obstacles = np.zeros((0, 2)) if with_movers else outline - [plant.x, plant.y]
        res = dw.choose(obstacles, v0, w0, sent, plant.th, 0.0, 0.85, movers)
        sent = (res.v, res.omega)
        plant.command(t, *sent)
        plant.advance(t, check_contact)
    return faults, plant.speeds()[0]


def test_a_head_on_walker_is_hit_when_static_and_yielded_to_when_moving():
    faults, _ = head_on(with_movers=False)
    assert faults and max(faults) > 0.2  # a static check brakes too late
    for lateral in (0.1, -0.3, 0.6):
        faults, _ = head_on(with_movers=True, lateral=lateral)
        assert faults == []


def test_a_walker_ahead_going_the_same_way_is_followed_not_stopped_for():
    dw = DynamicWindow(ROBOT, CFG)
    ahead = MovingObstacles(np.array([[1.0, 0.0]]), np.array([[0.8, 0.0]]), np.array([0.3]))
    moving = dw.choose(np.zeros((0, 2)), 0.7, 0.0, (0.7, 0.0), 0.0, 0.0, 0.85, ahead)
    ring = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    outline = np.array([1.0, 0.0]) + 0.25 * np.c_[np.cos(ring), np.sin(ring)]
    static = dw.choose(outline, 0.7, 0.0, (0.7, 0.0), 0.0, 0.0, 0.85)
    assert moving.kind == "window" and not moving.yielded
    assert moving.v > static.v + 0.1 and moving.v > 0.5
