"""Grid occupancy map (§3.2.2, Eq. 8, Fig. 11): blur, ray update, shift, rotate, scans.

The real-scan tests use the CARMEN logs in ../shared/data/lrf/carmen and fail
when they are missing.
"""

import gzip
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from beobot_drake.datasets.carmen_log import carmen_angles, read_carmen_log
from beobot_drake.datasets.shared_data import shared_data_dir
from beobot_drake.messages import LaserScan, Odometry
from beobot_drake.navigation.blur import blur_map, blur_weights
from beobot_drake.navigation.grid_config import GridMapConfig
from beobot_drake.navigation.grid_map import GridMapper, map_motion
from beobot_drake.navigation.local_map import UNKNOWN_COST
from beobot_drake.navigation.nav_goal import NavGoal
from beobot_drake.navigation.scan_validation import ScanError, validate_scan
from beobot_drake.systems.grid_map import GridMap
from beobot_drake.timing_config import Latency, Timing

DATA = shared_data_dir()
CARMEN = DATA / "lrf" / "carmen"
CFG = GridMapConfig()
ROBOT = (CFG.robot_row, CFG.robot_col)


def _carmen(name: str) -> list:
    path = CARMEN / name
    assert path.exists(), f"real LRF data missing: {path} (see /work/shared/data/README.md)"
    return read_carmen_log(path)


@pytest.fixture(scope="module")
def intel() -> list:
    return _carmen("intel-corrected.log.gz")


def _odom(pose: tuple[float, float, float]) -> Odometry:
    return Odometry(stamp=0.0, heading=pose[2], distance=0.0, x=pose[0], y=pose[1], v=0.0,
                    omega=0.0)


def _near(mask: np.ndarray) -> np.ndarray:
    """``mask`` dilated by one cell (8-neighbourhood)."""
    p = np.pad(mask, 1)
    n, m = mask.shape
    return np.logical_or.reduce([p[1 + i:1 + i + n, 1 + j:1 + j + m]
                                 for i in (-1, 0, 1) for j in (-1, 0, 1)])


def _fan(ranges: np.ndarray, fov: float = math.radians(270.0)) -> LaserScan:
    n = len(ranges)
    return LaserScan(stamp=0.0, angle_min=-fov / 2, angle_increment=fov / (n - 1),
                     ranges=np.asarray(ranges, dtype=float), range_min=0.1, range_max=30.0)


# ---- Eq. 8 blur ------------------------------------------------------------------
def test_blur_weights_are_one_at_centre_and_point_two_at_the_far_corner():
    w = blur_weights(4)
    assert w.shape == (9, 9)
    assert w[4, 4] == 1.0
    for corner in (w[0, 0], w[0, 8], w[8, 0], w[8, 8]):
        assert corner == pytest.approx(0.2, abs=1e-12)
    assert w[4, 0] == pytest.approx(1.0 - 4.0 / (5.0 * math.sqrt(2.0)))
    assert np.all(np.diff(w[4, 4:]) < 0)  # falls with distance


def test_blur_equals_the_literal_eq8_maximum_and_leaves_unknown_at_099():
    rng = np.random.default_rng(3)
    d = rng.choice([-1.0, 0.0, 1.0], size=(40, 40), p=[0.3, 0.6, 0.1]).astype(np.float32)
    n = 4
    w = blur_weights(n)
    known = np.where(d < 0, 0.0, d)
    padded = np.pad(known, n)
    literal = np.zeros_like(known)
    for i in range(2 * n + 1):
        for j in range(2 * n + 1):
            literal = np.maximum(literal, w[i, j] * padded[i:i + 40, j:j + 40])
    b = blur_map(d, n)
    assert b.dtype == np.float32
    np.testing.assert_allclose(b[d >= 0], literal[d >= 0], atol=1e-6)
    assert np.all(b[d < 0] == np.float32(UNKNOWN_COST))


def test_unknown_cells_do_not_spread_and_an_obstacle_reaches_nsize_cells():
    d = np.zeros((30, 30), dtype=np.float32)
    d[:, :10] = -1.0                       # unknown block: no influence on free cells
    d[20, 20] = 1.0
    b = blur_map(d, 4)
    assert np.all(b[:, :10] == np.float32(UNKNOWN_COST))
    assert np.all(b[:12, 10:] == 0.0)
    assert b[20, 20] == 1.0
    assert b[24, 24] == pytest.approx(0.2, abs=1e-6)
    assert b[20, 25] == 0.0 and b[25, 25] == 0.0  # outside the nsize window


# ---- ray update, shift, rotate ----------------------------------------------------
def test_ray_update_marks_endpoints_occupied_rays_free_and_no_return_clears_to_the_edge():
    n = 1081
    ang = np.linspace(-0.75 * math.pi, 0.75 * math.pi, n)
    ahead = np.cos(ang) > 0.2
    ranges = np.where(ahead, 3.0 / np.maximum(np.cos(ang), 1e-9), np.inf)  # wall 3 m ahead
    beams = validate_scan(_fan(ranges))
    assert beams.no_return == np.count_nonzero(~ahead)
    m = GridMapper(CFG)
    mount = (CFG.lrf_mount_x, 0.0)
    obstacles = m.update(beams.points + mount, beams.clear_dirs, mount, 0.0)
    d = m.occupancy
    wall_row = CFG.robot_row - round((3.0 + CFG.lrf_mount_x) / CFG.cell)
    r, c = m.cells_of(obstacles)
    ok = (r >= 0) & (r < 64) & (c >= 0) & (c < 64)
    assert np.all(d[r[ok], c[ok]] == 1.0)
    assert np.all(r[ok] == wall_row)
    assert np.all(d[:wall_row] == -1.0)                      # behind the wall: never seen
    lrf_row = CFG.robot_row - round(CFG.lrf_mount_x / CFG.cell)
    assert np.all(d[wall_row + 1:lrf_row + 1, 20:45] == 0.0)
    assert d[CFG.robot_row, 0] == 0.0 and d[CFG.robot_row, 63] == 0.0  # no-return rays
    assert np.count_nonzero(d == 1.0) == len(np.unique(r[ok] * 64 + c[ok]))
    assert d[ROBOT] == -1.0 and d[63, CFG.robot_col] == -1.0  # the LRF's 90 deg blind spot


def test_move_shifts_down_by_whole_rows_and_keeps_the_robot_cell():
    m = GridMapper(CFG)
    m.occupancy[10, 32] = 1.0
    for _ in range(10):                                      # 10 x 5 cm = 3 rows + 5 cm
        m.move(0.05, 0.0)
        assert abs(m.offset[0]) <= CFG.cell / 2
    assert m.occupancy[13, 32] == 1.0 and m.occupancy[10, 32] == -1.0
    assert np.all(m.occupancy[:3] == -1.0)                  # vacated rows are unknown
    assert m.offset[0] == pytest.approx(0.05)
    snap = m.snapshot(0.0, 0.0, 0.0, np.zeros((0, 2)))
    assert tuple(snap.cell_of(np.zeros(2))) == ROBOT
    m.move(0.0, 0.31)                                        # 2 cells to the left
    assert m.occupancy[13, 34] == 1.0 and np.all(m.occupancy[:, :2] == -1.0)


def test_rotate_by_90_degrees_moves_an_obstacle_ahead_to_the_right():
    for delta, col in ((math.pi / 2, CFG.robot_col + 20), (-math.pi / 2, CFG.robot_col - 20)):
        m = GridMapper(CFG)
        m.occupancy[CFG.robot_row - 20, CFG.robot_col] = 1.0  # 3 m ahead
        m.rotate(delta)
        assert np.argwhere(m.occupancy == 1.0).tolist() == [[CFG.robot_row, col]]


def test_map_motion_projects_the_odometry_displacement_on_the_map_axes():
    prev = _odom((1.0, 2.0, 0.3))
    cur = _odom((2.0, 2.0, math.pi / 2 + 0.1))
    df, dl, psi = map_motion(prev, cur, math.pi / 2)          # map up = world +y
    assert (df, dl, psi) == pytest.approx((0.0, -1.0, 0.1))
    assert map_motion(None, cur, 0.0)[:2] == (0.0, 0.0)


# ---- scan validation --------------------------------------------------------------
def test_scan_validation_drops_and_counts_bad_beams():
    r = np.full(20, 5.0)
    r[[0, 1]] = np.nan
    r[2] = -np.inf
    r[3] = -1.0
    r[4] = 0.0
    r[5] = 0.05                                   # below range_min 0.1
    r[6] = np.inf                                  # no return
    r[7] = 31.0                                    # beyond range_max: no return
    beams = validate_scan(_fan(r))
    assert beams.dropped == 8 and beams.no_return == 2
    assert beams.points.shape == (12, 2)
    np.testing.assert_allclose(np.hypot(*beams.points.T), 5.0)
    assert validate_scan(_fan(r), max_range=4.0).no_return == 14


def test_scan_validation_refuses_bad_geometry_naming_the_field():
    with pytest.raises(ScanError, match=r"laser_scan\.ranges: expected 1081 beams, got 20"):
        validate_scan(_fan(np.ones(20)), expected_beams=1081)
    bad = LaserScan(stamp=0.0, angle_min=0.0, angle_increment=math.nan, ranges=np.ones(5),
                    range_min=0.1, range_max=30.0)
    with pytest.raises(ScanError, match=r"angle_increment.*nan"):
        validate_scan(bad)
    wide = LaserScan(stamp=0.0, angle_min=0.0, angle_increment=0.1, ranges=np.ones(100),
                     range_min=0.1, range_max=30.0)
    with pytest.raises(ScanError, match="angle_increment"):
        validate_scan(wide)
    with pytest.raises(ScanError, match="ranges"):
        validate_scan(_fan(np.ones((4, 4))))


def test_scan_validation_classifies_any_float_array():
    rng = np.random.default_rng(7)
    pool = np.array([np.nan, np.inf, -np.inf, 0.0, -0.0, 1e-300, 1e300, -1e300, 0.1, 30.0])
    for _ in range(50):
        r = np.where(rng.random(64) < 0.5, rng.choice(pool, 64), rng.normal(5, 20, 64))
        for range_max in (30.0, np.inf):
            scan = LaserScan(stamp=0.0, angle_min=-2.0, angle_increment=0.06, ranges=r,
                             range_min=0.1, range_max=range_max)
            beams = validate_scan(scan)
            assert beams.dropped + len(beams.points) == 64
            assert np.all(np.isfinite(beams.points))
            m = GridMapper(CFG)
            m.update(beams.points, beams.clear_dirs, (0.3, 0.0), 0.5)
            assert set(np.unique(m.occupancy)) <= {-1.0, 0.0, 1.0}


# ---- CARMEN reader ----------------------------------------------------------------
def _write_log(tmp_path: Path, line: str) -> Path:
    path = tmp_path / "bad.log.gz"
    with gzip.open(path, "wt") as f:
        f.write("PARAM robot_frontlaser_offset 0.0 nohost 0\n" + line + "\n")
    return path


def test_carmen_reader_names_file_line_and_field_of_a_malformed_line(tmp_path):
    tail = "0.5 0.2 0.1 0.5 0.2 0.1 12.5 pippo 12.5"
    assert read_carmen_log(_write_log(tmp_path, f"FLASER 3 1.0 2.0 3.0 {tail}"))[0].pose == \
        (0.5, 0.2, 0.1)
    path = _write_log(tmp_path, f"FLASER 3 1.0 abc 3.0 {tail}")
    with pytest.raises(ValueError, match=rf"{path}:2: field range\[1\]: .*'abc'"):
        read_carmen_log(path)
    with pytest.raises(ValueError, match=r":2: field logger_ts: missing"):
        read_carmen_log(_write_log(tmp_path, f"FLASER 3 1.0 2.0 3.0 {tail[:-5]}"))
    with pytest.raises(ValueError, match=r":2: field th: not a number"):
        read_carmen_log(_write_log(tmp_path, f"FLASER 3 1 2 3 {tail.replace('0.1', 'x', 1)}"))
    assert carmen_angles(180) == (-math.pi / 2, math.pi / 180)
    assert carmen_angles(361) == (-math.pi / 2, math.pi / 360)


# ---- real scans -------------------------------------------------------------------
def _map_one(rec, mapper: GridMapper, map_heading: float) -> tuple[np.ndarray, object]:
    beams = validate_scan(rec.laser_scan())
    psi = math.remainder(rec.pose[2] - map_heading, 2 * math.pi)
    return mapper.update(beams.points, beams.clear_dirs, (0.0, 0.0), psi), beams


@pytest.mark.parametrize("name", ["intel-corrected.log.gz", "aces-corrected.log.gz",
                                  "csail-corrected.log.gz"])
def test_real_scans_put_hits_at_endpoints_and_free_cells_along_rays(name):
    recs = _carmen(name)
    assert len(recs) > 300
    for rec in recs[::len(recs) // 8]:
        m = GridMapper(CFG)
        ends, beams = _map_one(rec, m, rec.pose[2])
        d = m.occupancy
        r, c = m.cells_of(ends)
        inside = (r >= 0) & (r < 64) & (c >= 0) & (c < 64)
        assert inside.sum() > 20
        assert np.all(d[r[inside], c[inside]] == 1.0)
        end_mask = np.zeros((64, 64), bool)
        end_mask[r[inside], c[inside]] = True
        assert np.count_nonzero((d == 1.0) & ~_near(end_mask)) == 0
        # Points along every ray, at least a cell short of its end.
        t = np.linspace(0.0, 1.0, 40)[:, None]
        length = np.hypot(*beams.points.T)
        along = beams.points * (t * np.maximum(length - CFG.cell, 0) / length)[..., None]
        ar, ac = m.cells_of(along.reshape(-1, 2))
        ok = (ar >= 0) & (ar < 64) & (ac >= 0) & (ac < 64)
        ar, ac = ar[ok], ac[ok]
        assert len(ar) > 1000
        hit = d[ar, ac] == 1.0
        assert np.all(d[ar[~hit], ac[~hit]] == 0.0)
        assert hit.mean() < 0.1


@pytest.mark.parametrize("name, gap", [("freiburg-079-corrected.log.gz", 5),
                                       ("intel-corrected.log.gz", 1)])
def test_real_scan_sequence_keeps_walls_consistent_under_the_logged_motion(name, gap):
    """Walls of scan k, moved by the logged motion, lie on the walls of scan k + gap.

    The map heading is set 0.6 rad off the robot heading, so both the forward
    and the lateral shift matter. The intel log keeps one scan per ~0.6 m, so
    its neighbour scan is already as far away as freiburg's fifth.
    """
    recs = _carmen(name)
    moved_hits, still_hits, per_scan = [], [], []
    for k in range(0, len(recs) - gap, len(recs) // 30):
        h = recs[k].pose[2] + 0.6
        first = GridMapper(CFG)
        _map_one(recs[k], first, h)
        moved = GridMapper(CFG, first.occupancy, first.offset)
        for j in range(k + 1, k + gap + 1):
            df, dl, _ = map_motion(_odom(recs[j - 1].pose), _odom(recs[j].pose), h)
            moved.move(df, dl)
        later = GridMapper(CFG, offset=moved.offset)
        _map_one(recs[k + gap], later, h)
        walls = _near(later.occupancy == 1.0)
        moved_hits.append(walls[moved.occupancy == 1.0])
        still_hits.append(walls[first.occupancy == 1.0])
        per_scan.append(moved_hits[-1].mean())
    pooled = np.concatenate(moved_hits).mean()
    assert pooled >= 0.7 and min(per_scan) >= 0.4, (pooled, per_scan)
    assert pooled > np.concatenate(still_hits).mean() + 0.1   # the motion is what aligns them


def test_real_scan_rotated_map_matches_the_scan_mapped_at_the_new_heading(intel):
    for rec in intel[::100]:
        turned = GridMapper(CFG)
        _map_one(rec, turned, rec.pose[2])
        turned.rotate(0.6)
        direct = GridMapper(CFG)
        _map_one(rec, direct, rec.pose[2] + 0.6)
        walls = _near(direct.occupancy == 1.0)
        assert walls[turned.occupancy == 1.0].mean() >= 0.9


# ---- Drake system -----------------------------------------------------------------
def test_grid_map_system_publishes_local_maps_and_counts_refused_scans():
    system = GridMap(config=CFG, timing=Timing(period=0.05, latency=Latency(mean=0.001)))
    ctx = system.CreateDefaultContext()
    ranges = np.full(1081, 4.0)
    ranges[:10] = np.nan
    system.GetInputPort("laser_scan").FixValue(ctx, _fan(ranges))
    system.GetInputPort("odometry").FixValue(ctx, _odom((0.0, 0.0, 1.0)))
    sim = Simulator(system, ctx)
    sim.AdvanceTo(0.06)
    out = system.GetOutputPort("local_map").Eval(ctx)
    assert out.value.frame_heading == pytest.approx(1.0)   # first odometry heading
    assert np.count_nonzero(out.value.occupancy == 1.0) > 50
    assert system.scan_stats(ctx) == (20, 0)
    system.GetInputPort("laser_scan").FixValue(ctx, _fan(np.full(100, 4.0)))
    sim.AdvanceTo(0.11)
    assert system.GetOutputPort("local_map").Eval(ctx).value is out.value
    assert system.scan_stats(ctx) == (20, 1)
    system.GetInputPort("laser_scan").FixValue(ctx, _fan(ranges))
    system.GetInputPort("odometry").FixValue(ctx, _odom((0.3 * math.cos(1.0),
                                                        0.3 * math.sin(1.0), 1.0)))
    system.GetInputPort("nav_goal").FixValue(ctx, NavGoal(stamp=0.1, map_heading=1.0 + math.pi,
                                                          goal=(5.0, 0.0), speed=0.5))
    sim.AdvanceTo(0.16)
    new = system.GetOutputPort("local_map").Eval(ctx).value
    assert new.frame_heading == pytest.approx(1.0 + math.pi)
    assert abs(new.robot_heading) == pytest.approx(math.pi)  # robot faces map "down"
    assert system.scan_stats(ctx) == (30, 1)


def test_grid_map_system_without_odometry_does_not_shift():
    system = GridMap(config=CFG, timing=Timing(period=0.05, latency=Latency(mean=0.001)))
    ctx = system.CreateDefaultContext()
    system.GetInputPort("laser_scan").FixValue(ctx, _fan(np.full(1081, 4.0)))
    sim = Simulator(system, ctx)
    sim.AdvanceTo(0.01)
    first = system.GetOutputPort("local_map").Eval(ctx).value
    sim.AdvanceTo(0.21)
    last = system.GetOutputPort("local_map").Eval(ctx).value
    assert last.stamp == first.stamp == 0.0 and last is not first
    assert (last.frame_heading, last.robot_heading, last.offset) == (0.0, 0.0, (0.0, 0.0))
    np.testing.assert_array_equal(last.occupancy, first.occupancy)


# ---- the low laser's layer (issue 17) -----------------------------------------------
def _low_map(low_scans: list[LaserScan | None]) -> tuple[list, GridMap, object]:
    """Local maps after each step: the LRF sees nothing (all no-return), the low laser
    ``low_scans[k]`` (None: port unconnected this step)."""
    system = GridMap(config=CFG, timing=Timing(period=0.05, latency=Latency(mean=0.001)))
    ctx = system.CreateDefaultContext()
    system.GetInputPort("odometry").FixValue(ctx, _odom((0.0, 0.0, 0.0)))
    sim = Simulator(system, ctx)
    maps = []
    for k, low in enumerate(low_scans):
        system.GetInputPort("laser_scan").FixValue(ctx, replace(_fan(np.full(1081, np.inf)),
                                                                stamp=0.05 * k))
        if low is not None:
            system.GetInputPort("low_laser_scan").FixValue(ctx, low)
        sim.AdvanceTo(0.05 * k + 0.01)
        maps.append(system.GetOutputPort("local_map").Eval(ctx).value)
    return maps, system, ctx


def _seat_scan(stamp: float) -> LaserScan:
    """A low scan with a 2.0 m hit straight ahead (a bench seat under the LRF plane) and
    one beam of each bad kind: NaN, -inf (too close), 0 (no data), below range_min."""
    ranges = np.full(1081, np.inf)
    ranges[535:546] = 2.0
    ranges[[0, 1, 2, 3]] = [np.nan, -np.inf, 0.0, 0.05]
    return replace(_fan(ranges), stamp=stamp, range_max=10.0)


def test_low_laser_marks_what_the_lrf_plane_misses_at_its_cell_and_counts_bad_beams():
    seat_row = CFG.robot_row - round((CFG.low_lrf_mount_x + 2.0) / CFG.cell)
    maps, system, ctx = _low_map([_seat_scan(0.0), None])
    for local in maps:  # the LRF's second no-return scan crosses the cell and keeps it
        assert local.occupancy[seat_row, CFG.robot_col] == 1.0
        assert local.occupancy[seat_row + 2, CFG.robot_col] == 0.0
        assert local.cost[seat_row, CFG.robot_col] == 1.0
    assert np.count_nonzero(maps[0].occupancy == 1.0) == 1
    # Its hits are obstacles of the map; the same scan is not traced or counted twice.
    assert np.any(np.all(np.abs(maps[0].obstacles - [2.3, 0.0]) < 1e-9, axis=1))
    # 4 bad beams, 1070 no-return ones (dropped counts every beam without an endpoint).
    assert system.low_scan_stats(ctx) == (1081 - 11, 0)
    assert system.scan_stats(ctx) == (2 * 1081, 0)
    paper, _, _ = _low_map([None, None])
    assert paper[-1].occupancy[seat_row, CFG.robot_col] == 0.0


def test_a_refused_low_scan_is_counted_and_the_lrf_map_goes_on():
    short = replace(_fan(np.full(100, 2.0)), stamp=0.0)
    maps, system, ctx = _low_map([short, _seat_scan(0.05)])
    assert np.count_nonzero(maps[0].occupancy == 1.0) == 0
    assert system.low_scan_stats(ctx) == (1081 - 11, 1)
    assert np.count_nonzero(maps[1].occupancy == 1.0) == 1
