"""Station-internal safety messages: e-stop requests and the watchdog's status.

They never reach the brain; the brain sees only the station ports of
``beobot_drake/messages.py``. Same conventions: frozen, read-only arrays,
``stamp`` in diagram time.
"""

from __future__ import annotations

from dataclasses import dataclass

from beobot_drake.messages import Immutable

# STATE_DEGRADED (issue 14): only a sensor the brain can drive without is stale; the
# command is capped at watchdog.degraded_max_speed. status_t.lcm declares the same values.
STATE_OK, STATE_STALE, STATE_ESTOP, STATE_DEGRADED = 0, 1, 2, 3
STATE_NAMES = {STATE_OK: "ok", STATE_STALE: "stop", STATE_ESTOP: "estop",
               STATE_DEGRADED: "degraded"}


@dataclass(frozen=True)
class EStop(Immutable):
    """``engaged`` stops the robot until a message with ``engaged`` False releases it."""

    stamp: float
    engaged: bool
    source: str = ""


@dataclass(frozen=True)
class ChannelHealth(Immutable):
    """Counts of one channel: received = accepted + rejected; dropped = sequence gaps."""

    channel: str
    received: int
    rejected: int
    dropped: int
    # Seconds since the newest accepted message; -1 before the first.
    age: float


@dataclass(frozen=True)
class WatchdogStatus(Immutable):
    """What the watchdog decided at ``stamp`` and why (published as ``status_t``)."""

    stamp: float
    state: int
    estop: bool
    # Every stale sensor, required or degradable (``missing`` ones included).
    stale: tuple[str, ...]
    command_v: float
    command_omega: float
    output_v: float
    output_omega: float
    channels: tuple[ChannelHealth, ...]
    last_error: str = ""
