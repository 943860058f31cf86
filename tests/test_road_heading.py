"""Road heading: histogram filter, VP angle modes, lateral lock and Eq. 7 (§3.2.1, Fig. 9)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from beobot_drake.messages import ImuReading
from beobot_drake.perception.road.heading_filter import (
    HeadingFilterState,
    update_heading_filter,
    wrap,
)
from beobot_drake.perception.road.road_config import HeadingConfig
from beobot_drake.perception.road.road_heading import (
    LateralLock,
    RoadHeadingEstimator,
    RoadHeadingState,
    centre_deviation_px,
    lateral_correction,
    line_signatures,
    update_lateral_lock,
    vp_angle,
)
from beobot_drake.perception.road.road_messages import RoadLines
from beobot_drake.sensors.sensor_config import CameraConfig

W, H = 320, 240
HORIZON = 119.5
CAM_H = 1.17
FX = 0.5 * W / math.tan(math.radians(30.0))
CX = 0.5 * (W - 1)
# The exact mm/px of the bottom row for this camera (the paper's 9.525 is its robot's).
EXACT = replace(HeadingConfig(), mm_per_px=1000.0 * CAM_H / (H - 1 - HORIZON))
# The paper's lateral reference: hold the position the lock was taken at.
LOCK = replace(EXACT, lateral_reference="lock")


DEFAULT = HeadingConfig()


def feed(state: HeadingFilterState, readings) -> HeadingFilterState:
    for r in readings:
        state = update_heading_filter(state, float(r), DEFAULT)
    return state


def road_lines(stamp: float, vp_u: float, robot_left_m: float, ids=(0, 1),
               road_y=(3.0, -3.0)) -> RoadLines:
    """Ground lines at lateral road_y (m, left +) seen from a robot robot_left_m left of 0."""
    lines = []
    for y in road_y:
        rel = y - robot_left_m

        def u(v: float, rel: float = rel) -> float:
            return vp_u - rel * (v - HORIZON) / CAM_H
        lines.append([u(H - 1), H - 1, u(HORIZON + 20), HORIZON + 20])
    return RoadLines(stamp=stamp, vp=(vp_u, HORIZON), lines=np.array(lines),
                     scores=np.ones(len(lines)), ids=np.array(ids), horizon_row=HORIZON,
                     width=W, height=H)


# ---- histogram filter ---------------------------------------------------------

def test_filter_is_invalid_until_enough_samples_then_averages_the_best_bins() -> None:
    rng = np.random.default_rng(0)
    readings = 0.3 + np.radians(1.0) * rng.standard_normal(100)
    cfg = HeadingConfig()
    state = feed(HeadingFilterState(), readings[:cfg.min_samples - 1])
    assert not state.valid
    state = feed(state, readings[cfg.min_samples - 1:])
    assert state.valid and len(state.history) == 100
    assert abs(state.estimate - 0.3) < math.radians(0.3)
    assert state.confidence >= 0.75


def test_filter_stays_invalid_on_spread_readings() -> None:
    rng = np.random.default_rng(1)
    state = feed(HeadingFilterState(), rng.uniform(-math.radians(40), math.radians(40), 300))
    assert not state.valid and state.confidence < 0.75


def test_filter_updates_only_when_75_percent_lie_within_three_bins() -> None:
    state = feed(HeadingFilterState(), np.full(100, 0.31))
    shifted = 0.31 + math.radians(20.0)  # within the 30 deg gate, outside the 3 bins
    state = feed(state, np.full(40, shifted))
    assert state.estimate == pytest.approx(0.31)  # 60% / 40%: no update
    state = feed(state, np.full(40, shifted))
    assert state.estimate == pytest.approx(shifted)  # 80% at the new value


def test_filter_rejects_readings_beyond_30_degrees_then_follows_a_real_turn() -> None:
    cfg = HeadingConfig()
    state = feed(HeadingFilterState(), np.full(100, 1.0))
    outlier = 1.0 + math.radians(40.0)
    after = feed(state, np.full(10, outlier))
    assert after.estimate == pytest.approx(1.0) and after.history == state.history
    assert len(after.rejected) == 10
    assert feed(after, [1.0]).rejected == ()  # an accepted reading ends the run
    turned = 1.0 + math.pi / 2
    state = feed(state, np.full(cfg.reject_reset_samples - 1, turned))
    assert state.estimate == pytest.approx(1.0)
    state = feed(state, [turned])
    assert state.estimate == pytest.approx(turned)


def test_filter_wraps_around_pi() -> None:
    rng = np.random.default_rng(2)
    readings = [wrap(math.pi + math.radians(1.5) * x) for x in rng.standard_normal(100)]
    state = feed(HeadingFilterState(), readings)
    assert state.valid and abs(wrap(state.estimate - math.pi)) < math.radians(0.5)


# ---- VP angle and Eq. 7 -------------------------------------------------------

def test_paper_mode_is_0_16875_deg_per_px_fig9() -> None:
    paper = replace(HeadingConfig(), vp_angle_mode="paper")
    assert math.degrees(vp_angle(160.0 + 120.0, W, 60.0, paper)) == pytest.approx(-20.25)
    assert math.degrees(vp_angle(0.0, W, 60.0, paper)) == pytest.approx(27.0)


def test_intrinsics_mode_inverts_the_pinhole_projection() -> None:
    cfg = HeadingConfig()
    for deg in (-25.0, -10.0, 0.0, 4.0, 10.0):
        u = CX - FX * math.tan(math.radians(deg))  # a road deg CCW of the axis
        assert math.degrees(vp_angle(u, W, 60.0, cfg)) == pytest.approx(deg)
    assert math.degrees(vp_angle(W - 0.5, W, 60.0, cfg)) == pytest.approx(-30.0)


def test_unknown_vp_angle_mode_names_the_field() -> None:
    with pytest.raises(ValueError, match="vp_angle_mode = 'degrees'"):
        RoadHeadingEstimator(replace(HeadingConfig(), vp_angle_mode="degrees"), 60.0)


def test_eq7_lateral_correction_matches_fig9() -> None:
    # Fig. 9: 22.8 px of lateral deviation at 9.525 mm/px over long(g) = 7.2 m -> 1.73 deg.
    delta = 22.8 * 0.009525
    theta = lateral_correction(0.5, -delta, 7.2)  # robot right of the lock: steer left
    assert math.degrees(theta - 0.5) == pytest.approx(1.73, abs=0.005)
    assert lateral_correction(0.5, delta, 7.2) == pytest.approx(0.5 - (theta - 0.5))


# ---- lateral lock ----------------------------------------------------------------

def test_lateral_lock_measures_the_shift_from_the_first_position_whatever_the_yaw() -> None:
    lock = update_lateral_lock(LateralLock(), road_lines(0.0, 160.0, 0.0), EXACT)
    assert lock.locked and lock.deviation_px == 0.0
    for t, (vp_u, left) in enumerate([(160.0, 0.4), (120.0, 0.4), (210.0, -0.25)], start=1):
        lock = update_lateral_lock(lock, road_lines(t / 30, vp_u, left), EXACT)
        assert lock.deviation_px * EXACT.mm_per_px / 1000 == pytest.approx(left, abs=1e-6)


def test_lines_joining_the_lock_keep_its_reference() -> None:
    lock = update_lateral_lock(LateralLock(), road_lines(0.0, 160.0, 0.0, ids=(0, 1)), LOCK)
    both = road_lines(0.1, 160.0, 0.3, ids=(0, 1, 2), road_y=(3.0, -3.0, 1.0))
    lock = update_lateral_lock(lock, both, LOCK)
    only_new = road_lines(0.2, 160.0, 0.5, ids=(2,), road_y=(1.0,))
    lock = update_lateral_lock(lock, only_new, LOCK)
    assert lock.deviation_px * LOCK.mm_per_px / 1000 == pytest.approx(0.5, abs=1e-6)


def test_lock_resets_after_a_new_position_holds_and_relocks_on_new_lines() -> None:
    cfg = LOCK
    lock = update_lateral_lock(LateralLock(), road_lines(0.0, 160.0, 0.0), cfg)
    t = 0.0
    while t < cfg.reset_hold_s - 0.1:  # 1.2 m off, held, but not yet long enough
        t += 1 / 30
        lock = update_lateral_lock(lock, road_lines(t, 160.0, 1.2), cfg)
    assert lock.deviation_px * cfg.mm_per_px / 1000 == pytest.approx(1.2)
    for _ in range(6):
        t += 1 / 30
        lock = update_lateral_lock(lock, road_lines(t, 160.0, 1.2), cfg)
    assert lock.deviation_px == 0.0  # the new position is the new centre
    t += 0.5  # all lines replaced, within relock_after_s: keep the last deviation
    lock = update_lateral_lock(lock, road_lines(t, 160.0, 1.5), cfg)
    lock = update_lateral_lock(lock, road_lines(t, 160.0, 2.0, ids=(7, 8)), cfg)
    assert lock.ids == (0, 1)
    lock = update_lateral_lock(lock, road_lines(t + 1.1, 160.0, 2.0, ids=(7, 8)), cfg)
    assert lock.ids == (7, 8) and lock.deviation_px == 0.0


def test_a_drifting_deviation_does_not_reset_the_lock() -> None:
    cfg = LOCK
    lock = update_lateral_lock(LateralLock(), road_lines(0.0, 160.0, 0.0), cfg)
    for k in range(1, 300):  # 10 s, moving back from 1.5 m at 0.1 m/s
        lock = update_lateral_lock(lock, road_lines(k / 30, 160.0, 1.5 - 0.1 * k / 30), cfg)
    assert lock.deviation_px * cfg.mm_per_px / 1000 == pytest.approx(1.5 - 0.1 * 299 / 30)


def _metres(lock: LateralLock, cfg: HeadingConfig) -> float:
    return lock.deviation_px * cfg.mm_per_px / 1000


def test_centre_reference_measures_the_offset_from_the_road_centre_at_once() -> None:
    # Locked 1.2 m left of the centre of a 6 m road: the paper's lock reads 0,
    # the centre reference 1.2 m, and keeps it past the reset hold.
    first = road_lines(0.0, 160.0, 1.2)
    assert _metres(update_lateral_lock(LateralLock(), first, LOCK), LOCK) == 0.0
    lock = update_lateral_lock(LateralLock(), first, EXACT)
    assert _metres(lock, EXACT) == pytest.approx(1.2, abs=1e-6)
    for k in range(1, int(30 * (EXACT.reset_hold_s + 1))):
        lock = update_lateral_lock(lock, road_lines(k / 30, 160.0, 1.2), EXACT)
    assert _metres(lock, EXACT) == pytest.approx(1.2, abs=1e-6)
    # An off-centre road (centre at y = -1) of a different width.
    lock = update_lateral_lock(lock, road_lines(10.0, 140.0, 0.0, road_y=(1.5, -3.5)), EXACT)
    assert _metres(lock, EXACT) == pytest.approx(1.0, abs=1e-6)


def test_centre_reference_uses_the_innermost_lines_and_carries_through_one_side() -> None:
    # A building line 2 m beyond the left road edge does not move the centre.
    lines = road_lines(0.0, 160.0, 0.4, ids=(0, 1, 2), road_y=(5.0, 3.0, -3.0))
    lock = update_lateral_lock(LateralLock(), lines, EXACT)
    assert _metres(lock, EXACT) == pytest.approx(0.4, abs=1e-6)
    # Then only the left edge is seen: the lock, anchored on the centre, carries it.
    lock = update_lateral_lock(lock, road_lines(0.1, 160.0, 0.7, ids=(1,), road_y=(3.0,)),
                               EXACT)
    assert _metres(lock, EXACT) == pytest.approx(0.7, abs=1e-6)


def test_centre_reference_ignores_an_implausible_road_width() -> None:
    # Lines 20 m apart are not one road's edges: fall back to the plain lock.
    wide = road_lines(0.0, 160.0, 1.0, road_y=(10.0, -10.0))
    assert _metres(update_lateral_lock(LateralLock(), wide, EXACT), EXACT) == 0.0
    assert math.isnan(centre_deviation_px(line_signatures(wide), EXACT))


# ---- the estimator step -----------------------------------------------------------

def test_estimator_is_invalid_until_stable_then_outputs_eq7() -> None:
    est = RoadHeadingEstimator(EXACT, CameraConfig().fov_deg)
    state = RoadHeadingState()
    yaw, rel = 0.7, math.radians(-6.0)
    u = CX - FX * math.tan(rel)
    out = None
    for k in range(40):
        imu = ImuReading(stamp=k / 30 + 0.004, heading=yaw, yaw_rate=0.0)
        state, out = est.step(state, imu, road_lines(k / 30, u, 0.0 if k == 0 else 0.3))
        if k < EXACT.min_samples - 1:
            assert not out.valid and out.heading == yaw
    assert out.valid and out.stamp == pytest.approx(39 / 30)
    assert out.road_direction == pytest.approx(yaw + rel, abs=math.radians(0.3))
    assert out.lateral == pytest.approx(0.3, abs=1e-6)
    assert out.heading == pytest.approx(out.road_direction - math.atan(0.3 / 7.2))
    again, _ = est.step(state, ImuReading(stamp=1.4, heading=yaw, yaw_rate=0.0),
                           road_lines(39 / 30, u, 0.3))
    assert again.filter_state.history == state.filter_state.history  # same frame: no sample


def test_reading_uses_the_imu_heading_at_the_frame_time() -> None:
    est = RoadHeadingEstimator(HeadingConfig(), 60.0)
    imu = ImuReading(stamp=1.1, heading=0.5, yaw_rate=0.4)
    reading = est.road_reading(imu, road_lines(1.0, CX, 0.0))
    assert reading == pytest.approx(0.5 - 0.4 * 0.1)
