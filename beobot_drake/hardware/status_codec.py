"""The watchdog's ``WatchdogStatus`` <-> ``beobot_lcm.status_t`` bytes (the heartbeat).

The heartbeat also carries ``time_origin_utime``, the wall time of the
station's diagram time 0, so ``beobot replay`` maps a log's wall times onto the
diagram time of the recorded run.
"""

from beobot_drake.hardware.beobot_lcm import status_t
from beobot_drake.hardware.converters import MessageRejected, decode_lcm
from beobot_drake.hardware.safety_messages import STATE_NAMES, ChannelHealth, WatchdogStatus
from beobot_drake.hardware.station_clock import StationClock


def encode_status(status: WatchdogStatus, *, utime: int, seq: int, origin_utime: int) -> bytes:
    m = status_t()
    m.utime, m.seq, m.time_origin_utime = utime, seq, origin_utime
    m.state, m.estop, m.stale = status.state, status.estop, ",".join(status.stale)
    m.command_v, m.command_omega = status.command_v, status.command_omega
    m.output_v, m.output_omega = status.output_v, status.output_omega
    m.num_channels = len(status.channels)
    m.channels = [c.channel for c in status.channels]
    m.received = [c.received for c in status.channels]
    m.rejected = [c.rejected for c in status.channels]
    m.dropped = [c.dropped for c in status.channels]
    m.age = [c.age for c in status.channels]
    m.last_error = status.last_error
    return m.encode()


def decode_status(data: bytes, channel: str, clock: StationClock) -> tuple[WatchdogStatus, int]:
    """A heartbeat as a ``WatchdogStatus`` and the sender's ``time_origin_utime``."""
    m = decode_lcm(status_t, data, channel)
    if m.state not in STATE_NAMES:
        raise MessageRejected(channel, "state", m.state, "not a status_t.STATE_* value")
    channels = tuple(ChannelHealth(*row) for row in zip(
        m.channels, m.received, m.rejected, m.dropped, m.age, strict=True))
    status = WatchdogStatus(
        stamp=clock.to_time(m.utime), state=m.state, estop=m.estop,
        stale=tuple(s for s in m.stale.split(",") if s), command_v=m.command_v,
        command_omega=m.command_omega, output_v=m.output_v, output_omega=m.output_omega,
        channels=channels, last_error=m.last_error)
    return status, m.time_origin_utime
