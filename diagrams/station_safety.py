"""The sim station's safety layer: faults, sensor gates and the watchdog (issue 14).

Between each sim sensor and the station's output port (DESIGN.md "Faults"):

    sensor model -> SensorFaults (if the scenario has faults for the port)
                 -> SensorGate (declared bounds, counts) -> station port

and between the ``motor_command`` input and the drive, the same
``SafetyWatchdog`` the hardware station runs, fed by the gates' ``Received``
counts. So the brain sees a faulty sensor as a robot's brain would, and a
lost or implausible required sensor stops the robot for the same reasons as
on the robot. ``MakeSimStation`` calls ``export`` for each sensor and
``connect_command`` once.
"""

from __future__ import annotations

from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort

from beobot_drake.config import Scenario
from beobot_drake.diagrams.hardware_station import sensor_periods
from beobot_drake.faults.fault_spec import FaultSpec, parse_faults
from beobot_drake.hardware.safety import missing_after
from beobot_drake.messages import EncoderReading
from beobot_drake.systems.safety_log import SafetyLog
from beobot_drake.systems.sensor_faults import SensorFaults
from beobot_drake.systems.sensor_gate import SensorGate, sensor_bounds
from beobot_drake.systems.watchdog import SafetyWatchdog

# The encoders are a plain LeafSystem port with an EncoderReading model (systems/encoders.py).
_MODELS = {"wheel_encoders": EncoderReading(0.0, 0, 0)}
# The safety log's sampling period (s): when a fault was noticed, to this resolution.
SAFETY_LOG_PERIOD = 0.05


class StationSafety:
    """Builds the safety layer into the sim station's ``builder``."""

    def __init__(self, builder: DiagramBuilder, scenario: Scenario) -> None:
        self._b = builder
        self._scenario = scenario
        self.faults: tuple[FaultSpec, ...] = parse_faults(scenario.faults)
        self._periods = sensor_periods(scenario, scenario.hardware)
        self._received: dict[str, OutputPort] = {}
        self.log: SafetyLog | None = None

    def export(self, source: OutputPort, port: str) -> None:
        """Export sensor output ``source`` as station port ``port`` through faults and gate."""
        b, wd = self._b, self._scenario.hardware.watchdog
        model = _MODELS.get(port)
        faults = tuple(f for f in self.faults if f.port == port)
        if faults:
            injector = b.AddSystem(SensorFaults(port=port, faults=faults, model_value=model))
            b.Connect(source, injector.GetInputPort("sensor"))
            source = injector.GetOutputPort(port)
        gate = b.AddSystem(SensorGate(port=port, bounds=sensor_bounds(port, self._scenario.station),
                                      period=wd.period, model_value=model,
                                      max_age=missing_after(port, self._periods[port], wd)))
        b.Connect(source, gate.GetInputPort("raw"))
        b.ExportOutput(gate.GetOutputPort(port), port)
        self._received[port] = gate.GetOutputPort("received")

    def connect_command(self, drive_command: InputPort) -> None:
        """``motor_command`` in -> watchdog -> ``drive_command``; exports ``safety_status``."""
        b, hw = self._b, self._scenario.hardware
        for f in self.faults:
            if f.port and f.port not in self._received:
                raise ValueError(f"--fault {f.spec!r}: the station has no {f.port} "
                                 f"(is station.{f.kind}.enabled false?)")
        periods = {p: self._periods[p] for p in self._received}
        watchdog = b.AddSystem(SafetyWatchdog(config=hw.watchdog, limits=hw.limits,
                                              periods=periods))
        for port, received in self._received.items():
            b.Connect(received, watchdog.GetInputPort(port))
        b.ExportInput(watchdog.GetInputPort("motor_command"), "motor_command")
        b.Connect(watchdog.GetOutputPort("motor_command"), drive_command)
        b.ExportOutput(watchdog.GetOutputPort("status"), "safety_status")
        self.log = b.AddSystem(SafetyLog(SAFETY_LOG_PERIOD))
        b.Connect(watchdog.GetOutputPort("status"), self.log.GetInputPort("status"))

    @property
    def missing(self) -> tuple[str, ...]:
        """The ``stop_if_absent`` sensors the station does not have."""
        return tuple(s for s in self._scenario.hardware.watchdog.stop_if_absent
                     if s not in self._received)
