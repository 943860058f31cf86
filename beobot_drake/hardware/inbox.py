"""One LCM channel's receive side: validate, count, keep the newest good message.

DESIGN.md "Hardware deployment", Safety: a malformed, truncated, oversized or
NaN-containing message is rejected and counted; it never crashes the loop and
never reaches the brain, which only ever sees ``Received.message``, the newest
message that passed its decoder. Sequence-number gaps count as dropped
(lost in transport). A message that decodes but lies outside its sensor's
declared physical bounds (``plausibility.py``, issue 14) is rejected the same
way: ``bounds.check(message, reference)``. ``offer`` is meant to be
subscribed to the raw channel (``DrakeLcm.Subscribe``) so it sees every
message, even those a slower diagram step never samples; it never raises,
because LCM calls it from C. ``admit`` is the same bookkeeping for a message
that needs no decoding (the sim station's ``SensorGate``). Pure Python; the
Drake side is ``systems/lcm_serializers.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from beobot_drake.hardware.converters import MessageRejected
from beobot_drake.hardware.plausibility import Implausible, SensorBounds
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.messages import Immutable

# decode(data, channel, clock) -> (message, sequence number); raises MessageRejected.
Decoder = Callable[[bytes, str, StationClock], tuple[object, int]]


@dataclass(frozen=True)
class Received(Immutable):
    """A channel's newest accepted message (None before the first) and its counts."""

    channel: str
    message: object = None
    received: int = 0
    rejected: int = 0
    dropped: int = 0
    last_error: str = ""
    # What the bounds check the next message against; None: ``message``.
    reference: object = None

    @property
    def accepted(self) -> int:
        return self.received - self.rejected


def admit(r: Received, message: object, bounds: SensorBounds | None) -> Received:
    """``r`` after one more ``message`` arrived: accepted, or rejected by ``bounds``."""
    r = replace(r, received=r.received + 1)
    if bounds is not None:
        ref = check_reference(r)
        try:
            bounds.check(message, ref)
        except Implausible as err:
            return replace(reject(r, f"{r.channel}: {err}"),
                           reference=bounds.advance(ref, message))
        return replace(r, message=message, reference=bounds.anchor(ref, message))
    return replace(r, message=message, reference=None)


def check_reference(r: Received) -> object:
    """What the channel's next message is checked against."""
    return r.message if r.reference is None else r.reference


def reject(r: Received, why: str) -> Received:
    """``r`` with its newest arrival counted as rejected for ``why``."""
    return replace(r, rejected=r.rejected + 1, last_error=why)


class ChannelInbox:
    """Feeds every message of ``channel`` through ``decode``; ``latest`` is the result."""

    def __init__(self, channel: str, decode: Decoder, clock: StationClock,
                 max_bytes: int, bounds: SensorBounds | None = None) -> None:
        self.channel = channel
        self._decode = decode
        self._bounds = bounds
        self._clock = clock
        self._max_bytes = max_bytes
        self._last_seq: int | None = None
        self.latest = Received(channel)

    def offer(self, data: bytes) -> Received:
        """Validate one message; return (and keep) the updated ``Received``."""
        r = self.latest
        try:
            if len(data) > self._max_bytes:
                raise MessageRejected(self.channel, "size", f"{len(data)} bytes",
                                      f"larger than max_message_bytes ({self._max_bytes})")
            message, seq = self._decode(data, self.channel, self._clock)
        except MessageRejected as err:
            return self._keep(reject(replace(r, received=r.received + 1), str(err)))
        except Exception as err:  # a decoder bug must not kill the loop either
            return self._keep(reject(replace(r, received=r.received + 1),
                                     f"{self.channel}: decoder failed: {type(err).__name__}: "
                                     f"{err}"))
        # A sender restart (seq going back) is not a loss.
        if self._last_seq is not None and seq > self._last_seq + 1:
            r = replace(r, dropped=r.dropped + seq - self._last_seq - 1)
        self._last_seq = seq
        return self._keep(admit(r, message, self._bounds))

    def _keep(self, r: Received) -> Received:
        self.latest = r
        return r
