"""The safety watchdog between the brain's motor command and the motors.

DESIGN.md "Hardware deployment", Safety; the rules are in
``beobot_drake/hardware/safety.py``. ``motor_command`` in is the brain's
``MotorCommand`` (None before its first, or unconnected: both stop the robot);
``estop`` and the sensor inputs are the subscribers' ``Received`` values. A
periodic update (``config.period``) notes when each channel's accepted count
moves; the outputs are computed at evaluation time from those arrival times,
so the command goes to zero at most min(``stale_factor`` x period,
``max_stale``) + ``config.period`` after a required sensor's last accepted
message (a message outside the sensor's bounds is not accepted: issue 14),
and from the start for a ``stop_if_absent`` sensor the station lacks
(``periods`` has no entry for it: the LRF switched off). A stale
``degraded_sensors`` entry caps the speed instead.
``status`` is a ``WatchdogStatus`` for the heartbeat. The hardware station
and the sim station (``diagrams/sim_station.py``) both put it before the
motors.
"""

from pydrake.common.value import Value
from pydrake.systems.framework import EventStatus, LeafSystem

from beobot_drake.hardware.hardware_config import CommandLimits, WatchdogConfig
from beobot_drake.hardware.inbox import Received
from beobot_drake.hardware.safety import (
    ages,
    max_age,
    no_arrivals,
    observe,
    safe_command,
    stale_sensors,
    watchdog_state,
)
from beobot_drake.hardware.safety_messages import ChannelHealth, WatchdogStatus
from beobot_drake.messages import MotorCommand

ESTOP = "estop"
MAX_ERROR_CHARS = 500


class SafetyWatchdog(LeafSystem):
    """Zero velocity on stale or missing required sensors or e-stop; a speed cap on a stale
    degradable sensor; clamp everything else.

    .. pydrake_system::

        name: SafetyWatchdog
        input_ports:
        - motor_command
        - estop
        - <one per monitored sensor port, e.g. laser_scan>
        output_ports:
        - motor_command
        - status
    """

    def __init__(self, *, config: WatchdogConfig, limits: CommandLimits,
                 periods: dict[str, float]) -> None:
        super().__init__()
        self.set_name("watchdog")
        self._limits = limits
        self._required = tuple(config.required_sensors)
        self._degraded_speed = config.degraded_max_speed
        self._max_age = {s: max_age(periods[s], config)
                         for s in (*config.required_sensors, *config.degraded_sensors)
                         if s in periods}
        self._missing = tuple(s for s in config.stop_if_absent if s not in periods)
        # Same model value as the sim drive's input; the brain may still send None first.
        self._cmd = self.DeclareAbstractInputPort("motor_command",
                                                  Value[object](MotorCommand(0.0, 0.0, 0.0)))
        self._inputs = {name: self.DeclareAbstractInputPort(name, Value[object](Received(name)))
                        for name in (*periods, ESTOP)}
        self._arrivals = self.DeclareAbstractState(Value[object](no_arrivals(tuple(self._inputs))))
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period, 0.0, self._observe)
        prereqs = {self._cmd.ticket(), self._inputs[ESTOP].ticket(),
                   self.abstract_state_ticket(self._arrivals), self.time_ticket()}
        self.DeclareAbstractOutputPort(
            "motor_command", lambda: Value[object](MotorCommand(0.0, 0.0, 0.0)), self._calc_command,
            prerequisites_of_calc=prereqs)
        self.DeclareAbstractOutputPort(
            "status", lambda: Value[object](None), self._calc_status,
            prerequisites_of_calc=prereqs | {p.ticket() for p in self._inputs.values()})

    def _observe(self, context, state) -> EventStatus:
        accepted = {name: self._received(context, name).accepted for name in self._inputs}
        arrivals = state.get_abstract_state(self._arrivals).get_value()
        state.get_mutable_abstract_state(self._arrivals).set_value(
            observe(arrivals, accepted, context.get_time()))
        return EventStatus.Succeeded()

    def _decide(self, context) -> tuple[int, tuple[str, ...], bool, MotorCommand]:
        t = context.get_time()
        stale = stale_sensors(context.get_abstract_state(self._arrivals).get_value(), t,
                              self._max_age)
        estop_msg = self._received(context, ESTOP).message
        estop = estop_msg is not None and estop_msg.engaged
        required = self._missing + tuple(s for s in stale if s in self._required)
        degraded = tuple(s for s in stale if s not in self._required)
        state = watchdog_state(required, estop, degraded)
        command = safe_command(t, self._command(context), state, self._limits,
                               self._degraded_speed)
        return state, required + degraded, estop, command

    def _received(self, context, name: str) -> Received:
        # An unconnected input (the sim station has no e-stop) has received nothing.
        port = self._inputs[name]
        return port.Eval(context) if port.HasValue(context) else Received(name)

    def _command(self, context) -> MotorCommand | None:
        # An unconnected input (no brain wired) is no command: the motors stay stopped.
        return self._cmd.Eval(context) if self._cmd.HasValue(context) else None

    def _calc_command(self, context, output) -> None:
        output.set_value(self._decide(context)[3])

    def _calc_status(self, context, output) -> None:
        state, stale, estop, out = self._decide(context)
        age = ages(context.get_abstract_state(self._arrivals).get_value(), context.get_time())
        received = {name: self._received(context, name) for name in self._inputs}
        health = tuple(ChannelHealth(r.channel, r.received, r.rejected, r.dropped,
                                     age[name] if r.accepted else -1.0)
                       for name, r in received.items())
        errors = "; ".join(r.last_error for r in received.values() if r.last_error)
        cmd = self._command(context)
        output.set_value(WatchdogStatus(
            stamp=context.get_time(), state=state, estop=estop, stale=stale,
            command_v=cmd.v if cmd is not None else 0.0,
            command_omega=cmd.omega if cmd is not None else 0.0,
            output_v=out.v, output_omega=out.omega, channels=health,
            last_error=errors[:MAX_ERROR_CHARS]))
