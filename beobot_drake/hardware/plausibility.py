"""Declared physical bounds of each sensor, and the checks against them (issue 14).

The safety layer's second line after message validation (``converters.py``):
a message that decodes fine can still be physically impossible (every range 0,
5 beams from a 1,081-beam laser, a yaw rate of 1e300 rad/s, a compass jump the
gyro did not feel, a wheel counter that counts faster than the wheel can turn,
a blank frame). Such data is dropped and counted like a malformed message, so
when it persists the watchdog sees the sensor as lost (``safety.py``). The
hardware inbox (``inbox.py``) and the sim station's ``SensorGate`` run the same
checks. Pure functions of plain numbers; ``check(message, reference)`` takes
the channel's reference for the checks that compare two samples: the newest
accepted message, or what ``advance`` made of it since (the IMU's heading
carried by the gyro).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.messages import EncoderReading, Image, ImuReading, LaserScan
from beobot_drake.navigation.scan_validation import ScanError, check_scan_bounds

# Frames are checked for contrast on every 4th pixel of every 4th row.
_CONTRAST_STRIDE = 4


class Implausible(ValueError):
    """A message outside its sensor's declared bounds; ``field`` and ``value`` say where."""

    def __init__(self, field: str, value: object, why: str) -> None:
        super().__init__(f"{field} = {value!r}: {why}")
        self.field, self.value = field, value


class Bounds:
    """A sensor's declared bounds: ``check(message, reference)`` raises ``Implausible``;
    ``advance`` is the reference a refused message leaves for the next check (by
    default the one it had: the newest accepted message)."""

    def advance(self, reference: object, refused: object) -> object:
        return reference

    def anchor(self, reference: object, accepted: object) -> object:
        """The reference after ``accepted``: by default the accepted message (None)."""
        return None


@dataclass(frozen=True)
class ScanBounds(Bounds):
    """LRF: beam count, range limits (m), largest fraction of beams without a range."""

    num_beams: int
    range_min: float
    range_max: float
    max_invalid_fraction: float

    def check(self, scan: LaserScan, previous: object = None) -> None:
        try:
            check_scan_bounds(scan, num_beams=self.num_beams, range_min=self.range_min,
                              range_max=self.range_max,
                              max_invalid_fraction=self.max_invalid_fraction)
        except ScanError as err:
            field, _, why = str(err).partition(": ")
            raise Implausible(field.removeprefix("laser_scan."),
                              f"{np.size(scan.ranges)} beams", why) from None


@dataclass(frozen=True)
class ImuBounds(Bounds):
    """Gyro range (rad/s), compass range (rad), largest compass step against the gyro (rad).

    The compass is checked against the reference heading carried forward by
    the gyro. A refused reading still advances the reference by its gyro rate
    (``advance``): a compass fault (a bias) leaves the gyro good, so when the
    bias goes the compass agrees with the gyro-carried heading again, also
    after a turn. Over a gap in arrivals longer than ``max_gap`` the rates at
    the two ends say nothing about the turn in between; it counts as
    ``max_gap`` (after a gap the watchdog has stopped the robot).
    """

    max_yaw_rate: float
    max_abs_heading: float
    max_heading_jump: float
    max_gap: float = 0.5

    def check(self, reading: ImuReading, previous: ImuReading | None = None) -> None:
        rate, heading = reading.yaw_rate, reading.heading
        if not abs(rate) <= self.max_yaw_rate:
            raise Implausible("yaw_rate", rate, f"beyond the gyro's +-{self.max_yaw_rate} rad/s")
        if not abs(heading) <= self.max_abs_heading:
            raise Implausible("heading", heading,
                              f"beyond the compass's +-{self.max_abs_heading:.4g} rad")
        if previous is None or reading.stamp < previous.stamp:
            return
        # The compass must move as the gyro says it turned (the reference itself, or a
        # refused reading that carried it, has the same stamp: no turn).
        predicted = self._carried(previous, reading)
        jump = math.remainder(heading - predicted, 2.0 * math.pi)
        if abs(jump) > self.max_heading_jump:
            raise Implausible("heading", heading,
                              f"{math.degrees(jump):+.1f} deg from the gyro's prediction "
                              f"{predicted:.4f} (limit {math.degrees(self.max_heading_jump):.1f}"
                              " deg)")

    def advance(self, reference: ImuReading | None, refused: ImuReading) -> ImuReading | None:
        """The reference after ``refused``: carried by its gyro rate if that is plausible."""
        if reference is None or not (abs(refused.yaw_rate) <= self.max_yaw_rate
                                     and refused.stamp > reference.stamp):
            return reference
        return ImuReading(refused.stamp, math.remainder(self._carried(reference, refused),
                                                        2.0 * math.pi), refused.yaw_rate)

    def anchor(self, reference: ImuReading | None, accepted: ImuReading) -> ImuReading | None:
        """A gyro that repeats its reading to the bit (real gyro noise never does) is not
        trusted to re-anchor the heading: the reference goes on by the gyro, so a stuck
        gyro parts from a turning compass and is refused once they differ by
        ``max_heading_jump``."""
        if (reference is not None and accepted.stamp > reference.stamp
                and accepted.yaw_rate == reference.yaw_rate):
            return self.advance(reference, accepted)
        return None

    def _carried(self, reference: ImuReading, reading: ImuReading) -> float:
        """``reference``'s heading carried to ``reading``'s stamp by the gyro (trapezoid)."""
        dt = min(reading.stamp - reference.stamp, self.max_gap)
        return reference.heading + 0.5 * (reference.yaw_rate + reading.yaw_rate) * dt


@dataclass(frozen=True)
class EncoderBounds(Bounds):
    """The fastest a wheel counter can count (ticks/s), over at most ``max_gap`` seconds.

    The gap is capped so that a counter reset (counts back to 0) stays
    implausible however long ago the last accepted reading was: the counts
    must come back within ``max_tick_rate`` x ``max_gap`` of it (6,000 ticks,
    1.6 m of wheel travel, by default). While the encoders are stale the
    watchdog holds the robot, so a counter that returns after a real dropout
    is within that. A reset in the first 1.6 m of a run is not caught.
    """

    max_tick_rate: float
    max_gap: float = 0.5

    def check(self, reading: EncoderReading, previous: EncoderReading | None = None) -> None:
        if previous is None:
            return
        dt = min(reading.stamp - previous.stamp, self.max_gap)
        for side in ("left_ticks", "right_ticks"):
            step = abs(getattr(reading, side) - getattr(previous, side))
            # One tick of slack: a count may land just after a read.
            if step > 1 and not (dt > 0 and (step - 1) / dt <= self.max_tick_rate):
                raise Implausible(side, getattr(reading, side),
                                  f"{step} ticks in {dt:.4f} s from {getattr(previous, side)}: "
                                  f"faster than {self.max_tick_rate:g} ticks/s")


@dataclass(frozen=True)
class ImageBounds(Bounds):
    """Frame size (px) and the fewest grey levels a real scene spans; a frame may not
    repeat the previous one (the sim camera has no noise, so a robot standing still in
    a still scene reads as a frozen camera: the watchdog then caps a speed that is 0)."""

    width: int
    height: int
    min_contrast: int

    def check(self, image: Image, previous: Image | None = None) -> None:
        rgb = np.asarray(image.rgb)
        if rgb.shape != (self.height, self.width, 3) or rgb.dtype != np.uint8:
            raise Implausible("rgb", f"{rgb.dtype} {rgb.shape}",
                              f"expected uint8 ({self.height}, {self.width}, 3)")
        sample = rgb[::_CONTRAST_STRIDE, ::_CONTRAST_STRIDE]
        spread = int(sample.max()) - int(sample.min())
        if spread < self.min_contrast:
            raise Implausible("rgb", f"{spread} grey levels",
                              f"a blank frame (black or covered lens): fewer than "
                              f"{self.min_contrast}")
        # Sensor noise never repeats a frame to the bit: this one is a frozen camera's.
        if (previous is not None and image.stamp != previous.stamp
                and np.array_equal(rgb, previous.rgb)):
            raise Implausible("rgb", f"frame of {image.stamp:.3f} s",
                              f"the same pixels as the frame of {previous.stamp:.3f} s: a "
                              "frozen camera")


SensorBounds = ScanBounds | ImuBounds | EncoderBounds | ImageBounds


def plausible(bounds: SensorBounds, message: object, previous: object = None) -> bool:
    """``bounds.check(message, previous)`` passes."""
    try:
        bounds.check(message, previous)
    except Implausible:
        return False
    return True
