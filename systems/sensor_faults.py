"""SensorFaults: injects the faults of one sensor port into its data (issue 14).

Sits in the sim station between a sensor model and the station's output, so
the brain sees a lost, frozen, biased or implausible sensor exactly as a
robot would (DESIGN.md "Faults"). ``<port>`` is computed on demand:
``sensor`` passed through every fault in order
(``beobot_drake/faults/transforms.py``). The faults that need the sensor's
reading at their start or end (lost, frozen, stuck, slip, reset) capture it
with one update event at that time, so the run stays deterministic and costs
no event in between.
"""

from __future__ import annotations

import math

from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.faults.fault_spec import FaultSpec
from beobot_drake.faults.transforms import faulted

# The period of an event meant to fire once (at its offset) in any run.
_ONCE_PERIOD = 1e9


class SensorFaults(LeafSystem):
    """The faults ``faults`` applied to sensor port ``port``.

    .. pydrake_system::

        name: SensorFaults
        input_ports:
        - sensor
        output_ports:
        - <port>
    """

    def __init__(self, *, port: str, faults: tuple[FaultSpec, ...],
                 model_value: object = None) -> None:
        super().__init__()
        self.set_name(f"{port}_faults")
        self._faults = faults
        self._in = self.DeclareAbstractInputPort("sensor", Value[object](model_value))
        # Per fault: (sensor's message at the start, at the end); None until then.
        self._captured = self.DeclareAbstractState(
            Value[object](tuple((None, None) for _ in faults)))
        for i, f in enumerate(faults):
            self.DeclarePeriodicUnrestrictedUpdateEvent(
                _ONCE_PERIOD, f.start, lambda c, s, i=i: self._capture(c, s, i, 0))
            if math.isfinite(f.end):
                self.DeclarePeriodicUnrestrictedUpdateEvent(
                    _ONCE_PERIOD, f.end, lambda c, s, i=i: self._capture(c, s, i, 1))
        self.DeclareAbstractOutputPort(
            port, lambda: Value[object](model_value), self._calc,
            prerequisites_of_calc={self._in.ticket(), self.time_ticket(),
                                   self.abstract_state_ticket(self._captured)})

    def _chain(self, context, captured: tuple, upto: int) -> object:
        """The sensor's message at the context time through the first ``upto`` faults."""
        msg, t = self._in.Eval(context), context.get_time()
        for f, (at_start, at_end) in zip(self._faults[:upto], captured, strict=False):
            msg = faulted(f, msg, t, at_start, at_end)
        return msg

    def _capture(self, context, state, i: int, which: int) -> EventStatus:
        captured = state.get_abstract_state(self._captured).get_value()
        pair = list(captured[i])
        pair[which] = self._chain(context, captured, i)
        state.get_mutable_abstract_state(self._captured).set_value(
            (*captured[:i], tuple(pair), *captured[i + 1:]))
        return EventStatus.Succeeded()

    def _calc(self, context, output) -> None:
        captured = context.get_abstract_state(self._captured).get_value()
        output.set_value(self._chain(context, captured, len(self._faults)))
