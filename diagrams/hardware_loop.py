"""The hardware station wired to a brain: what ``beobot deploy`` and ``beobot replay`` run.

The brain comes from a factory so the same wiring serves the real navigation
brain, a test brain and replays:

    brain_factory(builder, scenario, world, trace) -> (inputs, motor_command)

adds the brain's systems to ``builder`` and returns ``inputs``, a mapping from
station output port name (``camera_image``, ``laser_scan``, ``imu``,
``wheel_encoders``) to the brain input port(s) it feeds, and the brain's
``motor_command`` output port (a ``MotorCommand``). ``ground_truth`` does not
exist on the hardware station, so it cannot leak into the brain here.

The brain always drives a hardware loop: the manual driver reads ground truth,
which a robot does not have. So the loop runs ``brain_scenario(scenario)``,
``driver = "autonomous"`` whatever the scenario says, and the factory, the
schedule and the trace all see the brain's modules.
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from beobot_drake.config import Scenario
from beobot_drake.diagrams.hardware_station import HardwareStation, MakeHardwareStation
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import LoadedWorld

BrainInputs = Mapping[str, InputPort | Sequence[InputPort]]
BrainFactory = Callable[[DiagramBuilder, Scenario, LoadedWorld, TimingTrace],
                        tuple[BrainInputs, OutputPort]]


@dataclass
class HardwareLoop:
    diagram: Diagram
    station: HardwareStation
    station_system: Diagram
    trace: TimingTrace
    # The scenario the loop runs: ``brain_scenario`` of the one given.
    scenario: Scenario


def brain_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with the brain as its driver (a copy unless it already is)."""
    return scenario if scenario.driver == "autonomous" else replace(scenario, driver="autonomous")


def MakeHardwareLoop(scenario: Scenario, world: LoadedWorld, brain_factory: BrainFactory, *,
                     lcm: DrakeLcmInterface | None = None,
                     config: HardwareConfig | None = None,
                     clock: StationClock | None = None,
                     trace: TimingTrace | None = None) -> HardwareLoop:
    """The hardware station on ``lcm`` plus the factory's brain, connected by port name.

    ``config`` defaults to the scenario's ``hardware`` settings.
    """
    scenario = brain_scenario(scenario)
    trace = trace if trace is not None else TimingTrace()
    station = MakeHardwareStation(scenario, lcm, config=config, clock=clock)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    inputs, motor_command = brain_factory(b, scenario, world, trace)
    outputs = [st.get_output_port(i).get_name() for i in range(st.num_output_ports())]
    for name, ports in inputs.items():
        if name not in outputs:
            raise ValueError(f"brain_factory: input {name!r} is not a hardware station output; "
                             f"station outputs: {', '.join(outputs)}")
        for port in [ports] if isinstance(ports, InputPort) else ports:
            b.Connect(st.GetOutputPort(name), port)
    b.Connect(motor_command, st.GetInputPort("motor_command"))
    diagram = b.Build()
    diagram.set_name("hardware_loop")
    return HardwareLoop(diagram, station, station.diagram, trace, scenario)
