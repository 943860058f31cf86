"""Fault specs: ``KIND:MODE[=VALUE]@START[+DURATION]`` (DESIGN.md "Faults", issue 14).

``camera:black@120+30`` blacks the camera out from t = 120 s for 30 s;
``imu:bias=30@60`` adds 30 degrees to the compass from t = 60 s to the end of
the run (no duration: the rest of the run). Kinds and modes:

- ``camera``: ``lost`` (no new frames), ``black``, ``frozen`` (the frame at
  the start, repeated with new stamps);
- ``lrf``: ``lost``, ``nan`` (every beam NaN), ``zero`` (every range 0),
  ``short[=N]`` (only the first N beams, default 5);
- ``imu``: ``lost``, ``bias[=DEG]`` (a compass jump, default 30), ``stuck``
  (the gyro holds its reading at the start);
- ``encoders``: ``lost``, ``slip[=PCT]`` (the left wheel counts PCT % fast,
  default 20), ``reset`` (both counters restart from 0; a reset lasts);
- ``kidnap:move=N@T``: at T the robot is carried N m along its route; the
  odometry does not see it (no duration);
- ``<module>:overrun[=F]@T+D``: the named brain module's latency times F
  (default 5) for triggers in [T, T + D).

Pure parsing, no Drake; a bad spec raises ``FaultSpecError`` naming the spec
and the bad part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

SENSOR_MODES: dict[str, dict[str, float | None]] = {
    # mode -> default value (None: the mode takes no value)
    "camera": {"lost": None, "black": None, "frozen": None},
    "lrf": {"lost": None, "nan": None, "zero": None, "short": 5.0},
    "imu": {"lost": None, "bias": 30.0, "stuck": None},
    "encoders": {"lost": None, "slip": 20.0, "reset": None},
    "kidnap": {"move": None},
}
OVERRUN_FACTOR = 5.0
# The station output port each sensor kind's faults act on.
SENSOR_PORT = {"camera": "camera_image", "lrf": "laser_scan", "imu": "imu",
               "encoders": "wheel_encoders"}


class FaultSpecError(ValueError):
    """A ``--fault`` spec that cannot be parsed; the message names the spec and the part."""


@dataclass(frozen=True)
class FaultSpec:
    """One fault: ``kind`` (sensor, ``kidnap`` or a module name), ``mode``, ``value``,
    active for ``start <= t < end`` (``end`` is inf without a duration)."""

    spec: str
    kind: str
    mode: str
    start: float
    end: float = math.inf
    value: float = math.nan

    @property
    def port(self) -> str:
        """The station port the fault acts on ("" for kidnap and overruns)."""
        return SENSOR_PORT.get(self.kind, "")

    def active(self, t: float) -> bool:
        return self.start <= t < self.end


def _number(spec: str, part: str, text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise FaultSpecError(f"--fault {spec!r}: {part} {text!r} is not a number") from None
    if not math.isfinite(x):
        raise FaultSpecError(f"--fault {spec!r}: {part} {text!r} must be finite")
    return x


def parse_fault(spec: str) -> FaultSpec:
    """Parse one spec (see the module docstring)."""
    head, at, when = spec.strip().partition("@")
    kind, colon, mode_part = head.partition(":")
    if not (at and colon and kind and mode_part):
        raise FaultSpecError(f"--fault {spec!r}: expected KIND:MODE@START[+DURATION], "
                             "e.g. camera:black@120+30")
    mode, eq, value_text = mode_part.partition("=")
    start_text, plus, duration_text = when.partition("+")
    start = _number(spec, "start", start_text)
    if start < 0:
        raise FaultSpecError(f"--fault {spec!r}: start {start_text!r} must be >= 0")
    duration = _number(spec, "duration", duration_text) if plus else math.inf
    if not duration > 0:
        raise FaultSpecError(f"--fault {spec!r}: duration {duration_text!r} must be > 0")
    if kind in SENSOR_MODES:
        modes = SENSOR_MODES[kind]
        if mode not in modes:
            raise FaultSpecError(f"--fault {spec!r}: mode {mode!r} of {kind}: valid modes "
                                 f"are {', '.join(modes)}")
        default = modes[mode]
    elif mode == "overrun":
        default = OVERRUN_FACTOR
    else:
        raise FaultSpecError(f"--fault {spec!r}: kind {kind!r}: valid kinds are "
                             f"{', '.join(SENSOR_MODES)}, or a module name with mode overrun")
    if kind == "kidnap" and not eq:
        raise FaultSpecError(f"--fault {spec!r}: kidnap needs a distance, e.g. kidnap:move=20@60")
    if kind == "kidnap" and plus:
        raise FaultSpecError(f"--fault {spec!r}: a kidnap is instantaneous: no +DURATION")
    if eq and default is None and kind != "kidnap":
        raise FaultSpecError(f"--fault {spec!r}: mode {mode!r} takes no value (={value_text})")
    value = _number(spec, f"value of {mode}", value_text) if eq else (
        math.nan if default is None else default)
    if mode == "short" and not (value >= 1 and value == int(value)):
        raise FaultSpecError(f"--fault {spec!r}: short={value_text}: a beam count >= 1")
    if mode == "overrun" and not value >= 1:
        raise FaultSpecError(f"--fault {spec!r}: overrun={value_text}: a factor >= 1")
    return FaultSpec(spec=spec.strip(), kind=kind, mode=mode, start=start,
                     end=start + duration, value=value)


def parse_faults(specs: list[str]) -> tuple[FaultSpec, ...]:
    """Parse every spec; two faults of one sensor may not overlap in time."""
    faults = tuple(parse_fault(s) for s in specs)
    for i, a in enumerate(faults):
        for b in faults[i + 1:]:
            if a.port and a.port == b.port and a.start < b.end and b.start < a.end:
                raise FaultSpecError(f"--fault {a.spec!r} and {b.spec!r}: two faults of "
                                     f"{a.kind} overlap in time")
    return faults
