"""``MakeLoop``: a station wired to a brain (DESIGN.md "Data flow"); what ``beobot
simulate``, ``beobot deploy`` and ``beobot replay`` run.

The station is ``MakeStation``'s, sim or hardware: both export the same brain
ports (``laser_scan``, ``camera_image``, ``imu``, ``wheel_encoders`` out,
``motor_command`` in). The brain is either

- None: the scenario's own driver on the sim station, the route-following
  manual driver that stands in for the paper's human driver (§4) or the
  autonomous navigation brain (``diagrams/brain.py``), with the brain log, the
  navigation visuals and the recorded streams; only the manual driver and the
  named oracles read ``ground_truth``;
- a ``BrainFactory``, so the same wiring serves the real navigation brain on
  the robot, a test brain and replays:

      brain(builder, scenario, world, trace) -> (inputs, motor_command)

  adds the brain's systems to ``builder`` and returns ``inputs``, a mapping
  from station output port name to the brain input port(s) it feeds, and the
  brain's ``motor_command`` output port (a ``MotorCommand``). ``ground_truth``
  does not exist on the hardware station, so it cannot leak into the brain
  there. A factory's brain always drives: the manual driver reads ground
  truth, which a robot does not have, so the loop runs
  ``brain_scenario(scenario)`` and the factory, the schedule and the trace
  all see the brain's modules.

The robot's camera is not the simulated one: on the hardware station,
``hardware.camera_calibration`` names the camera YAML ``beobot
calibrate-camera`` wrote, and its horizon (§3.2.1's "calibrated horizon
line") replaces ``road.geometry.horizon_row`` in the scenario the brain is
built from (``calibrated_scenario``).
"""

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, InputPort, OutputPort

from beobot_drake.config import Scenario
from beobot_drake.diagrams.brain import Brain, MakeBrain, MakeLocalizer
from beobot_drake.diagrams.hardware_station import HardwareStation
from beobot_drake.diagrams.module_registry import manual_localizes, scenario_schedule
from beobot_drake.diagrams.sim_station import SimStation
from beobot_drake.diagrams.visualization import AddNavigationVisuals, NavigationVisuals
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.perception.road.camera_calibration import (
    CameraCalibrationError,
    load_camera_calibration,
)
from beobot_drake.schedule import ScheduleEntry
from beobot_drake.station_ports import SENSOR_PORTS
from beobot_drake.systems.brain_log import BrainLog
from beobot_drake.systems.manual_driver import ManualDriver
from beobot_drake.systems.stream_recorder import StreamRecorder, StreamSpec
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.vision_artifacts import VisionArtifacts
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.topological_map import Route

# §4.1 samples the localization error at 30 Hz.
BRAIN_LOG_PERIOD = 1.0 / 30.0
# The streams a ROS 2 bag export records (analysis/export_mcap.py).
RECORDED_STREAMS = ("camera_image", "laser_scan", "imu", "odometry", "location",
                    "road_estimate", "motor_command")

BrainInputs = Mapping[str, InputPort | Sequence[InputPort]]
BrainFactory = Callable[[DiagramBuilder, Scenario, LoadedWorld, TimingTrace],
                        tuple[BrainInputs, OutputPort]]


@dataclass
class Loop:
    """The loop diagram and what a runner needs to drive and inspect it."""

    diagram: Diagram
    station: SimStation | HardwareStation
    station_system: Diagram
    trace: TimingTrace
    # The scenario the loop runs: a factory's brain runs ``brain_scenario`` of the one
    # given, calibrated on the hardware station.
    scenario: Scenario
    # The rest is the scenario's own driver's (``brain`` None).
    route: Route | None = None
    schedule: list[ScheduleEntry] = field(default_factory=list)
    # (route arc length reached, driver says finished) from the root context.
    progress: Callable[[Context], tuple[float, bool]] | None = None
    driver: ManualDriver | None = None
    brain: Brain | None = None
    brain_system: Diagram | None = None
    brain_log: BrainLog | None = None
    visuals: NavigationVisuals | None = None
    streams: StreamRecorder | None = None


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


def MakeLoop(station: SimStation | HardwareStation, brain: BrainFactory | None = None, *,
             scenario: Scenario, world: LoadedWorld | None,
             trace: TimingTrace | None = None,
             meshcat: Meshcat | None = None,
             artifacts: VisionArtifacts | None = None,
             frames: tuple[float, float] | None = None,
             frames_dir: Path | None = None,
             record_streams: bool = False) -> Loop:
    """``station`` (built from ``scenario``) wired to ``brain``, or to the scenario's driver.

    A sim station's loop records to the station's trace; a hardware station's
    to ``trace`` (default: a new one). The scenario's driver (``brain`` None)
    needs the sim station and ``world``; then ``frames`` = (t0, t1) records
    dashboard and local-map PNGs (Figs. 11, 13, 16) into ``frames_dir``,
    ``meshcat`` also shows the local map, paths and particles, and
    ``record_streams`` adds a ``StreamRecorder`` of the sensor and brain
    messages (for exports).
    """
    if isinstance(station, SimStation):
        if trace is not None:
            raise ValueError("MakeLoop: a sim station's loop records to the station's trace: "
                             "give it to MakeStation")
        trace = station.trace
    elif trace is None:
        trace = TimingTrace()
    if brain is not None:
        return _factory_loop(station, brain, scenario, world, trace)
    if not isinstance(station, SimStation) or world is None:
        raise ValueError("MakeLoop: the scenario's driver runs on the sim station and its "
                         "world; a hardware station needs a brain factory")
    schedule = scenario_schedule(scenario)
    route = world.route(scenario.route)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    if scenario.driver == "manual":
        if frames is not None:
            raise ValueError("--frames draws the brain's local map and localization: it needs "
                             "--driver autonomous")
        lrf_x = station.handles.lrf_frame.GetFixedPoseInBodyFrame().translation()[0]
        driver = b.AddSystem(ManualDriver(
            route=route, config=scenario.manual_driver,
            timing=schedule["manual_driver"].resolved_timing(scenario.manual_driver.timing),
            max_speed=scenario.station.drive.top_speed_full, lrf_mount_x=float(lrf_x),
            trace=trace, seed=scenario.random_seed))
        b.Connect(st.GetOutputPort("ground_truth"), driver.GetInputPort("ground_truth"))
        if scenario.station.lrf.enabled:
            b.Connect(st.GetOutputPort("laser_scan"), driver.GetInputPort("laser_scan"))
        b.Connect(driver.GetOutputPort("motor_command"), st.GetInputPort("motor_command"))
        log = lz = None
        if manual_localizes(scenario):
            # §4.1: localization is evaluated on routes a person drives.
            localizer = MakeLocalizer(scenario, route, schedule, artifacts=artifacts,
                                      trace=trace, sensors=_sensors(st))
            lz = b.AddSystem(localizer.diagram)
            for name in localizer.sensor_inputs:
                b.Connect(st.GetOutputPort(name), lz.GetInputPort(name))
            log = b.AddSystem(BrainLog(BRAIN_LOG_PERIOD))
            _connect_log(b, lz, log)
        streams = _add_streams(b, schedule, (st, driver, lz)) if record_streams else None
        diagram = _build(b, "closed_loop")
        ctx_of = driver.GetMyContextFromRoot
        return Loop(diagram, station, station.diagram, trace, scenario, route,
                    list(schedule.values()),
                    progress=lambda root: driver.progress(ctx_of(root)), driver=driver,
                    brain_log=log, streams=streams)

    nav = MakeBrain(scenario, route, schedule, artifacts=artifacts, trace=trace,
                    sensors=_sensors(st), buildings=world.campus.building_boxes())
    br = b.AddSystem(nav.diagram)
    for name in nav.sensor_inputs:
        b.Connect(st.GetOutputPort(name), br.GetInputPort(name))
    b.Connect(br.GetOutputPort("motor_command"), st.GetInputPort("motor_command"))
    log = b.AddSystem(BrainLog(BRAIN_LOG_PERIOD))
    _connect_log(b, br, log)
    visuals = AddNavigationVisuals(
        b, nav, st, topo=world.topo, route=route,
        out_dir=frames_dir if frames is not None else None, window=frames, meshcat=meshcat,
        landmarks=artifacts.landmarks if artifacts is not None else None,
        mm_per_px=scenario.road.heading.mm_per_px)
    streams = _add_streams(b, schedule, (st, br)) if record_streams else None
    diagram = _build(b, "closed_loop")
    goal = nav.modules["goal_manager"]

    def progress(root: Context) -> tuple[float, bool]:
        gt = st.GetOutputPort("ground_truth").Eval(st.GetMyContextFromRoot(root))
        s = route.project([gt.x, gt.y])[0]
        return s, goal.state(goal.GetMyContextFromRoot(root)).stopped

    return Loop(diagram, station, station.diagram, trace, scenario, route,
                list(schedule.values()), progress=progress, brain=nav, brain_system=nav.diagram,
                brain_log=log, visuals=visuals, streams=streams)


def _factory_loop(station: SimStation | HardwareStation, brain: BrainFactory,
                  scenario: Scenario, world: LoadedWorld | None, trace: TimingTrace) -> Loop:
    """``station`` plus the factory's brain, connected by port name."""
    scenario = brain_scenario(scenario)
    if isinstance(station, HardwareStation):
        scenario = calibrated_scenario(scenario, station.config)
    b = DiagramBuilder()
    st = b.AddSystem(station.diagram)
    inputs, motor_command = brain(b, scenario, world, trace)
    outputs = [st.get_output_port(i).get_name() for i in range(st.num_output_ports())]
    for name, ports in inputs.items():
        if name not in outputs:
            raise ValueError(f"brain_factory: input {name!r} is not a station output; "
                             f"station outputs: {', '.join(outputs)}")
        for port in [ports] if isinstance(ports, InputPort) else ports:
            b.Connect(st.GetOutputPort(name), port)
    b.Connect(motor_command, st.GetInputPort("motor_command"))
    name = "hardware_loop" if isinstance(station, HardwareStation) else "closed_loop"
    return Loop(_build(b, name), station, station.diagram, trace, scenario)


def _connect_log(b: DiagramBuilder, brain: Diagram, log: BrainLog) -> None:
    """Every BrainLog input the brain (or the manual run's localizer) exports."""
    for name in ("location", "nav_goal", "plan_mode", "landmark_match", "map_lateral"):
        if brain.HasOutputPort(name):
            b.Connect(brain.GetOutputPort(name), log.GetInputPort(name))


def _add_streams(b: DiagramBuilder, schedule: dict[str, ScheduleEntry],
                 producers: tuple) -> StreamRecorder:
    """A StreamRecorder of the ``RECORDED_STREAMS`` some module produces, each at its
    module's rate (the camera's every ``CAMERA_EVERY``-th frame, kept as JPEG)."""
    # Imported here: rosbags' type store costs a run that exports nothing.
    from beobot_drake.analysis.export_mcap import CAMERA_EVERY
    from beobot_drake.analysis.ros_messages import encode_jpeg

    specs = [StreamSpec.after_release(e, every=CAMERA_EVERY, keep=encode_jpeg)
             if e.output == "camera_image" else StreamSpec.after_release(e)
             for e in schedule.values() if e.output in RECORDED_STREAMS]
    recorder = b.AddSystem(StreamRecorder(specs))
    for spec in specs:
        source = next(p for p in producers if p is not None and p.HasOutputPort(spec.name))
        b.Connect(source.GetOutputPort(spec.name), recorder.GetInputPort(spec.name))
    return recorder


def _sensors(station: Diagram) -> tuple[str, ...]:
    """The sensor ports the station has (a sensor switched off has none)."""
    present = {station.get_output_port(i).get_name() for i in range(station.num_output_ports())}
    return tuple(p for p in SENSOR_PORTS if p in present)



def _build(b: DiagramBuilder, name: str) -> Diagram:
    diagram = b.Build()
    diagram.set_name(name)
    return diagram
