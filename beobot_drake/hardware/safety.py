"""The safety watchdog's rules, in plain Python (DESIGN.md "Hardware deployment").

- A sensor is stale when no new message was accepted for longer than
  ``stale_factor`` x its period (at most ``max_stale``); arrival is what
  counts, so a driver that keeps sending old stamps cannot hide, and clock
  offsets between computers cannot trip it. Messages outside the sensor's
  physical bounds are not accepted (``plausibility.py``, issue 14), so a blind
  laser or a runaway gyro goes stale like a silent one. A
  ``stop_if_absent`` sensor (the LRF) the station does not have at all is
  stale from the start.
- Stale required sensor, engaged e-stop or no brain command yet: zero velocity.
- Stale degradable sensor (the camera): the brain falls back (§3.2.3, last
  paragraph: road following and localization go on from odometry, the LRF
  still guards), and the speed is capped at ``degraded_max_speed``: the paper
  is silent on the speed, and a slower robot gives the LRF and the planner
  more time for what the camera no longer sees.
- Otherwise the brain's command is clamped to the robot's limits (§4: 0.89 m/s).
``systems/watchdog.py`` runs these rules in the diagram.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from beobot_drake.hardware.hardware_config import CommandLimits, WatchdogConfig
from beobot_drake.hardware.safety_messages import (
    STATE_DEGRADED,
    STATE_ESTOP,
    STATE_OK,
    STATE_STALE,
)
from beobot_drake.messages import MotorCommand

# Per sensor: (accepted count seen last, time the count last changed).
Arrivals = tuple[tuple[str, int, float], ...]


def no_arrivals(sensors: tuple[str, ...]) -> Arrivals:
    """Nothing seen yet: every sensor is stale until its first message."""
    return tuple((s, 0, -math.inf) for s in sensors)


def observe(arrivals: Arrivals, accepted: Mapping[str, int], t: float) -> Arrivals:
    """Note which sensors' accepted counts moved since the last look, at time ``t``."""
    return tuple((s, accepted[s], t if accepted[s] != n else last) for s, n, last in arrivals)


def ages(arrivals: Arrivals, t: float) -> dict[str, float]:
    """Seconds since each sensor's newest accepted message was seen (inf before the first)."""
    return {s: t - last for s, _, last in arrivals}


def stale_sensors(arrivals: Arrivals, t: float, max_age: Mapping[str, float]) -> tuple[str, ...]:
    """Required sensors (the keys of ``max_age``) older than their limit at ``t``."""
    age = ages(arrivals, t)
    return tuple(s for s in max_age if age[s] > max_age[s])


def max_age(period: float, config: WatchdogConfig) -> float:
    """How old a sensor's newest accepted message may be before it is stale (s)."""
    return min(config.stale_factor * period, config.max_stale)


def missing_after(sensor: str, period: float, config: WatchdogConfig) -> float:
    """A degradable sensor's port reads as missing (None) once its message is older than
    this, so the brain's fallbacks take over (§3.2.3); inf for every other sensor."""
    return max_age(period, config) if sensor in config.degraded_sensors else math.inf


def clamp(v: float, omega: float, limits: CommandLimits) -> tuple[float, float]:
    """(v, omega) within the limits; a non-finite component becomes 0."""
    v = min(max(v, -limits.max_reverse_speed), limits.max_speed) if math.isfinite(v) else 0.0
    w = limits.max_yaw_rate
    omega = min(max(omega, -w), w) if math.isfinite(omega) else 0.0
    return v, omega


def watchdog_state(stale: tuple[str, ...], estop: bool, degraded: tuple[str, ...] = ()) -> int:
    """``STATE_ESTOP`` beats ``STATE_STALE`` (a ``stale`` required sensor) beats
    ``STATE_DEGRADED`` (a ``degraded`` sensor stale) beats ``STATE_OK``."""
    if estop:
        return STATE_ESTOP
    return STATE_STALE if stale else STATE_DEGRADED if degraded else STATE_OK


def safe_command(t: float, command: MotorCommand | None, state: int,
                 limits: CommandLimits, degraded_max_speed: float = 0.0) -> MotorCommand:
    """The command the motors get at ``t``."""
    if state not in (STATE_OK, STATE_DEGRADED) or command is None:
        return MotorCommand(t, 0.0, 0.0)
    v, omega = clamp(command.v, command.omega, limits)
    if state == STATE_DEGRADED:
        v = min(max(v, -degraded_max_speed), degraded_max_speed)
    return MotorCommand(t, v, omega)
