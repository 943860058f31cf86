"""What each sensor fault does to the data (issue 14), as pure functions of messages.

``faulted(fault, message, t, at_start, at_end)`` is the message the station
delivers at ``t`` instead of the sensor's ``message``; ``at_start`` and
``at_end`` are the sensor's own messages at the fault's start and end times
(None before they happen). Before ``fault.start`` the message passes
unchanged, and so does it after ``fault.end``, except for the faults that
leave a lasting trace in a counter: a slipping wheel keeps the ticks it gained
and a reset counter never returns to its old count.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from beobot_drake.faults.fault_spec import FaultSpec
from beobot_drake.messages import EncoderReading, Image, ImuReading, LaserScan


def faulted(fault: FaultSpec, message: object, t: float, at_start: object,
            at_end: object) -> object:
    """``message`` as the faulty sensor delivers it at ``t``."""
    if t < fault.start or message is None:
        return message
    lasting = fault.kind == "encoders" and fault.mode in ("slip", "reset")
    if not fault.active(t) and not lasting:
        return message
    if fault.mode == "lost":
        return at_start  # nothing new arrives: the last message before the fault stays
    if at_start is None and fault.mode in _FROM_START:
        return message  # at the start instant itself, before the capture event has run
    return _TRANSFORMS[fault.kind](fault, message, t, at_start, at_end)


def _camera(fault: FaultSpec, msg: Image, t: float, at_start: Image,
            at_end: object) -> Image:
    if fault.mode == "black":
        return Image(stamp=msg.stamp, rgb=np.zeros_like(msg.rgb))
    return Image(stamp=msg.stamp, rgb=at_start.rgb)  # "frozen"


def _lrf(fault: FaultSpec, msg: LaserScan, t: float, at_start: object,
         at_end: object) -> LaserScan:
    r = np.asarray(msg.ranges, dtype=float)
    if fault.mode == "nan":
        return replace(msg, ranges=np.full_like(r, np.nan))
    if fault.mode == "zero":
        return replace(msg, ranges=np.zeros_like(r))
    return replace(msg, ranges=r[:int(fault.value)].copy())  # "short"


def _imu(fault: FaultSpec, msg: ImuReading, t: float, at_start: ImuReading,
         at_end: object) -> ImuReading:
    if fault.mode == "bias":
        return replace(msg, heading=math.remainder(msg.heading + math.radians(fault.value),
                                                   2.0 * math.pi))
    return replace(msg, yaw_rate=at_start.yaw_rate)  # "stuck"


def _encoders(fault: FaultSpec, msg: EncoderReading, t: float,
              at_start: EncoderReading, at_end: EncoderReading | None) -> EncoderReading:
    base = at_start
    if fault.mode == "reset":
        return replace(msg, left_ticks=msg.left_ticks - base.left_ticks,
                       right_ticks=msg.right_ticks - base.right_ticks)
    # "slip": the left wheel counts value % fast while the fault lasts, and keeps the gain.
    last = msg if fault.active(t) or at_end is None else at_end
    gain = round(fault.value / 100.0 * (last.left_ticks - base.left_ticks))
    return replace(msg, left_ticks=msg.left_ticks + gain)


# The modes that transform relative to the sensor's message at the fault's start.
_FROM_START = ("frozen", "stuck", "slip", "reset")
_TRANSFORMS = {"camera": _camera, "lrf": _lrf, "imu": _imu, "encoders": _encoders}
