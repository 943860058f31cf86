"""SafetyLog: the watchdog's status changes, a side log for the run summary (issue 14).

Samples the station watchdog's ``status`` every ``period`` and keeps a row
only when the state, the stale sensors or a channel's rejected count changed,
so a long run stays small. It never feeds back into the run;
``beobot_drake/faults/fault_report.py`` reads ``rows``.
"""

from __future__ import annotations

from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.faults.fault_report import SafetyRow
from beobot_drake.hardware.safety_messages import WatchdogStatus


class SafetyLog(LeafSystem):
    """Status transitions of the ``SafetyWatchdog``.

    .. pydrake_system::

        name: SafetyLog
        input_ports:
        - status
        output_ports: []
    """

    def __init__(self, period: float) -> None:
        super().__init__()
        self.set_name("safety_log")
        self._status = self.DeclareAbstractInputPort("status", Value[object](None))
        self.rows: list[SafetyRow] = []
        self.DeclarePeriodicPublishEvent(period, 0.0, self._sample)

    def _sample(self, context) -> EventStatus:
        s: WatchdogStatus | None = self._status.Eval(context)
        if s is None:
            return EventStatus.Succeeded()
        row = SafetyRow(context.get_time(), s.state, s.stale,
                        tuple((c.channel, c.rejected) for c in s.channels), s.last_error)
        if not self.rows or not self.rows[-1].same_as(row):
            self.rows.append(row)
        return EventStatus.Succeeded()
