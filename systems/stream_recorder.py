"""Side log of message streams at their rates, for exports only (ROS 2 bag, issue 12).

Each stream is sampled by its own periodic publish event, at the
producer's period and half a period after its release, and a message is
kept when it is a new one (a new object: Drake's copies of an ``Immutable``
message are the message itself). Kept messages go into
``streams[name]`` as (sample time, message), unwrapped from ``Stamped``
and passed through the stream's ``keep`` (e.g. a camera frame to JPEG
bytes, so a long run stays small). It never feeds back into the run; it is
added only when an export asks for it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from pydrake.common.value import Value
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from beobot_drake.messages import Stamped
from beobot_drake.schedule import ScheduleEntry


@dataclass(frozen=True)
class StreamSpec:
    """Sample input ``name`` every ``period`` s from ``offset``; store ``keep(message)``."""

    name: str
    period: float
    offset: float = 0.0
    keep: Callable[[object], object] | None = None

    @staticmethod
    def after_release(entry: ScheduleEntry, *, every: int = 1,
                      keep: Callable[[object], object] | None = None) -> StreamSpec:
        """Half a period after each release of ``entry``'s module (every ``every``-th one).

        Sampling between releases sees each message once, whichever side of
        a release the simulator puts an event that coincides with it.
        """
        period = entry.period * every
        release = entry.offset + entry.latency  # a variable latency's mean
        return StreamSpec(entry.output, period, math.fmod(release + 0.5 * entry.period, period),
                          keep)


class StreamRecorder(LeafSystem):
    """Keeps every new message of each stream with the time it was seen (module doc).

    .. pydrake_system::

        name: StreamRecorder
        input_ports:
        - (one per ``StreamSpec``, named after it)
        output_ports: []
    """

    def __init__(self, specs: list[StreamSpec]) -> None:
        super().__init__()
        self.set_name("stream_recorder")
        self.streams: dict[str, list[tuple[float, object]]] = {}
        for spec in specs:
            if not spec.period > 0:
                raise ValueError(f"StreamRecorder: stream {spec.name!r} needs a period > 0, "
                                 f"got {spec.period!r}")
            port = self.DeclareAbstractInputPort(spec.name, Value[object](None))
            self.streams[spec.name] = []
            self.DeclarePeriodicPublishEvent(
                spec.period, spec.offset,
                lambda context, spec=spec, port=port: self._sample(context, spec, port))
        self._last: dict[str, object] = {}

    def _sample(self, context: Context, spec: StreamSpec, port) -> EventStatus:
        if not port.HasValue(context):
            return EventStatus.DidNothing()
        value = port.Eval(context)
        if value is self._last.get(spec.name):
            return EventStatus.DidNothing()
        self._last[spec.name] = value
        msg = value.value if isinstance(value, Stamped) else value
        if msg is None:
            return EventStatus.DidNothing()
        self.streams[spec.name].append(
            (context.get_time(), msg if spec.keep is None else spec.keep(msg)))
        return EventStatus.Succeeded()
