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

The robot's camera is not the simulated one: ``hardware.camera_calibration``
names the camera YAML ``beobot calibrate-camera`` wrote, and its horizon
(§3.2.1's "calibrated horizon line") replaces ``road.geometry.horizon_row``
in the scenario the brain is built from (``calibrated_scenario``).
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace

from pydrake.lcm import DrakeLcmInterface
from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort

from beobot_drake.config import Scenario
from beobot_drake.diagrams.hardware_station import HardwareStation, MakeHardwareStation
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.perception.road.camera_calibration import (
    CameraCalibrationError,
    load_camera_calibration,
)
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


def calibrated_scenario(scenario: Scenario, config: HardwareConfig) -> Scenario:
    """``scenario`` with the road modules' horizon row from ``config.camera_calibration``
    (unchanged without one), in the rows of the station camera's frames.

    The YAML's intrinsics are scaled to ``station.camera``'s size (same aspect
    ratio). Raises ``CameraCalibrationError`` naming the setting, the file, the
    field and the value when the file is unreadable or malformed, or puts the
    horizon where the road modules cannot use it.
    """
    path = config.camera_calibration
    if not path:
        return scenario
    cam = scenario.station.camera
    try:
        cal = load_camera_calibration(path).for_size(cam.width, cam.height, path)
    except CameraCalibrationError as err:
        raise CameraCalibrationError(f"hardware.camera_calibration: {err}") from err
    horizon = cal.horizon_input()
    geometry = scenario.road.geometry
    lowest = cam.height - 2.0 - geometry.support_offset_px
    if not 0.0 <= horizon <= lowest:
        raise CameraCalibrationError(
            f"hardware.camera_calibration: {path}: horizon row {horizon:.2f} of the "
            f"{cam.width}x{cam.height} camera: must lie in [0, {lowest:g}] (the support row, "
            f"{geometry.support_offset_px:g} px below it, on the image)")
    road = replace(scenario.road, geometry=replace(geometry, horizon_row=horizon))
    return replace(scenario, road=road)


def MakeHardwareLoop(scenario: Scenario, world: LoadedWorld, brain_factory: BrainFactory, *,
                     lcm: DrakeLcmInterface | None = None,
                     config: HardwareConfig | None = None,
                     clock: StationClock | None = None,
                     trace: TimingTrace | None = None) -> HardwareLoop:
    """The hardware station on ``lcm`` plus the factory's brain, connected by port name.

    ``config`` defaults to the scenario's ``hardware`` settings; its camera
    calibration sets the brain's horizon (``calibrated_scenario``).
    """
    scenario = calibrated_scenario(brain_scenario(scenario), config or scenario.hardware)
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
