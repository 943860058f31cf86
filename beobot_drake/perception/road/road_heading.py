"""Absolute road heading and lateral correction from road lines and the IMU (§3.2.1, Eq. 7).

§3.2.1 and Fig. 9: the VP column converts to the road's angle from the
camera axis, plus the IMU heading gives an absolute road heading; the
histogram filter (``heading_filter``) turns those into theta_psi. The robot
is locked to its lateral position by keeping where the road lines cross the
image bottom; the pixel deviation converts at 9.525 mm/px to delta, and

    theta_road = theta_psi + atan(delta / long(g)),  long(g) = 7.2 m   (Eq. 7)

Conventions (REP-103): angles are CCW, so a VP right of centre means the
road points right of the camera, a negative angle. ``lateral`` is the
robot's offset from the locked position, positive when the robot is left of
it; delta, the locked position's offset from the robot, is its negative.

A line's lateral signature is its bottom-row column minus its horizon
column: for a ground line at lateral offset Y this is -Y (v_bottom - v_h) / h
for camera height h whatever the camera yaw (to 1/cos(yaw)), so turning the
robot does not read as a lateral shift. The paper's 9.525 mm/px matches
h / (v_bottom - v_h) for the simulated camera (1.17 m / 119.5 px = 9.8 mm/px).

The lock resets (§4.2, Fig. 26: "resetting the center whenever a new stable
lateral position is established") when the deviation has held near one
value at least ``reset_min_m`` away for ``reset_hold_s``, and re-locks when
no locked line has been seen for ``relock_after_s``.

The paper's lock keeps the robot wherever it was when the lock was taken,
so after a turn or an avoidance it can settle a metre or more off the road
centre (its real-robot lateral median is 1.37 m, §4.2). With
``lateral_reference = "centre"`` (the default) the lock is re-anchored on
the road centre whenever a line is seen on each side: a ground line at
lateral offset Y has signature -Y / (mm/px), so the centre between the
innermost left line (Y_L > 0) and right line (Y_R < 0) is at deviation
(sig_L + sig_R) / 2 px. The lock then carries that reference through frames
that see one side only. "lock" is the paper's behaviour.

The VP is measured at the frame's acquisition time; the IMU heading at that
time is the reading's heading minus yaw rate times the age difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from beobot_drake.messages import Immutable, ImuReading, RoadEstimate
from beobot_drake.perception.road.heading_filter import (
    HeadingFilterState,
    update_heading_filter,
    wrap,
)
from beobot_drake.perception.road.road_config import VP_ANGLE_MODES, HeadingConfig
from beobot_drake.perception.road.road_lines import x_at_row
from beobot_drake.perception.road.road_messages import RoadLines


def _check_mode(config: HeadingConfig) -> None:
    if config.vp_angle_mode not in VP_ANGLE_MODES:
        raise ValueError(f"road.heading.vp_angle_mode = {config.vp_angle_mode!r}: must be one of "
                         f"{', '.join(VP_ANGLE_MODES)}")


def vp_angle(u: float, width: int, fov_deg: float, config: HeadingConfig) -> float:
    """Road direction relative to the camera axis (rad, CCW) of a VP at column ``u``.

    "intrinsics": -atan((u - cx) / fx) for a pinhole camera of horizontal
    field of view ``fov_deg``, cx = (W - 1) / 2, fx = (W / 2) / tan(fov / 2).
    "paper": -(u - W/2) * 0.16875 deg (§3.2.1: 0 deg at the centre, 27 deg at
    the edge of a 320 px image).
    """
    _check_mode(config)
    if config.vp_angle_mode == "paper":
        return -math.radians((u - 0.5 * width) * config.deg_per_px)
    fx = 0.5 * width / math.tan(0.5 * math.radians(fov_deg))
    return -math.atan((u - 0.5 * (width - 1)) / fx)


def lateral_correction(theta_psi: float, lateral_m: float, long_g_m: float) -> float:
    """Eq. 7: theta_road = theta_psi + atan(delta / long(g)), delta = -lateral."""
    return theta_psi + math.atan(-lateral_m / long_g_m)


def line_signatures(road: RoadLines) -> np.ndarray:
    """Per line, bottom-row column minus horizon column (px): its lateral signature."""
    if len(road.lines) == 0:
        return np.zeros(0)
    return x_at_row(road.lines, road.height - 1) - x_at_row(road.lines, road.horizon_row)


@dataclass(frozen=True)
class LateralLock(Immutable):
    """Locked line signatures by tracker id, the deviation hold, the last sighting."""

    ids: tuple[int, ...] = ()
    signatures: tuple[float, ...] = ()
    deviation_px: float = 0.0
    last_seen: float = -math.inf
    hold_px: float = math.nan
    hold_since: float = math.nan

    @property
    def locked(self) -> bool:
        return len(self.ids) > 0


def centre_deviation_px(sig: np.ndarray, config: HeadingConfig) -> float:
    """The robot's offset from the road centre (px, + left), NaN without both sides.

    ``sig`` are a frame's line signatures (``line_signatures``). The centre
    lies between the innermost line left of the robot (negative signature)
    and the innermost one right of it (positive signature), when they are a
    plausible road width apart.
    """
    left, right = sig[sig < 0.0], sig[sig > 0.0]
    if left.size == 0 or right.size == 0:
        return math.nan
    inner_left, inner_right = float(left.max()), float(right.min())
    width_m = (inner_right - inner_left) * config.mm_per_px / 1000.0
    if not config.min_road_width_m <= width_m <= config.max_road_width_m:
        return math.nan
    return 0.5 * (inner_left + inner_right)


def update_lateral_lock(lock: LateralLock, road: RoadLines, config: HeadingConfig) -> LateralLock:
    """Measure the deviation of ``road``'s tracked lines from the lock; reset when due."""
    all_sig = line_signatures(road)
    tracked = road.ids >= 0
    ids = [int(i) for i in road.ids[tracked]]
    sig = all_sig[tracked]
    t = road.stamp
    if config.lateral_reference == "centre":
        centre = centre_deviation_px(all_sig, config)
        if math.isfinite(centre):
            return LateralLock(ids=tuple(ids), signatures=tuple(float(s) - centre for s in sig),
                               deviation_px=centre, last_seen=t)
    if not ids:
        return lock
    locked = dict(zip(lock.ids, lock.signatures, strict=True))
    common = [k for k, i in enumerate(ids) if i in locked]
    if not common:
        if lock.locked and t - lock.last_seen <= config.relock_after_s:
            return lock
        return LateralLock(ids=tuple(ids), signatures=tuple(float(s) for s in sig),
                           deviation_px=0.0, last_seen=t)
    dev = float(np.mean([sig[k] - locked[ids[k]] for k in common]))
    # Lines that are new to the lock join it where they would be at zero deviation.
    new_sig = tuple(locked.get(i, float(s) - dev) for i, s in zip(ids, sig, strict=True))
    hold_px, hold_since = lock.hold_px, lock.hold_since
    px_per_m = 1000.0 / config.mm_per_px
    if abs(dev) < config.reset_min_m * px_per_m:
        hold_px, hold_since = math.nan, math.nan
    elif not abs(dev - hold_px) <= config.reset_tol_m * px_per_m:
        hold_px, hold_since = dev, t
    elif t - hold_since >= config.reset_hold_s:
        return LateralLock(ids=tuple(ids), signatures=tuple(float(s) for s in sig),
                           deviation_px=0.0, last_seen=t)
    return LateralLock(ids=tuple(ids), signatures=new_sig, deviation_px=dev, last_seen=t,
                       hold_px=hold_px, hold_since=hold_since)


@dataclass(frozen=True)
class RoadHeadingState(Immutable):
    """The road heading module's memory: filter, lateral lock, last road lines used."""

    filter_state: HeadingFilterState = field(default_factory=HeadingFilterState)
    lock: LateralLock = field(default_factory=LateralLock)
    lines_stamp: float = -math.inf


class RoadHeadingEstimator:
    """Pure step: ``step(state, imu, road) -> (state, RoadEstimate)`` (§3.2.1, Eq. 7)."""

    def __init__(self, config: HeadingConfig, fov_deg: float) -> None:
        _check_mode(config)
        self._cfg = config
        self._fov = fov_deg

    def road_reading(self, imu: ImuReading, road: RoadLines) -> float:
        """Absolute road heading (rad) seen in ``road``, with the IMU heading at its stamp."""
        heading_then = imu.heading - imu.yaw_rate * (imu.stamp - road.stamp)
        return wrap(heading_then + vp_angle(road.vp[0], road.width, self._fov, self._cfg))

    def step(self, state: RoadHeadingState, imu: ImuReading,
             road: RoadLines | None) -> tuple[RoadHeadingState, RoadEstimate]:
        """Fold in ``road`` if it is new, then estimate the heading to drive at."""
        cfg = self._cfg
        filt, lock, lines_stamp = state.filter_state, state.lock, state.lines_stamp
        if road is not None and road.stamp > lines_stamp:
            lines_stamp = road.stamp
            if road.has_vp:
                filt = update_heading_filter(filt, self.road_reading(imu, road), cfg)
            lock = update_lateral_lock(lock, road, cfg)
        lateral = lock.deviation_px * cfg.mm_per_px / 1000.0
        stamp = lines_stamp if math.isfinite(lines_stamp) else imu.stamp
        if filt.valid:
            theta_psi = filt.estimate
            heading = wrap(lateral_correction(theta_psi, lateral, cfg.long_g_m))
        else:  # no stable road yet: hold the current heading
            theta_psi = heading = imu.heading
        estimate = RoadEstimate(stamp=float(stamp), heading=heading, road_direction=theta_psi,
                                lateral=lateral, valid=filt.valid, confidence=filt.confidence)
        return RoadHeadingState(filt, lock, lines_stamp), estimate
