"""The closed loop: a station wired to a driver (DESIGN.md "Data flow").

The driver is either the route-following manual driver that stands in for
the paper's human driver (§4), or the autonomous navigation brain
(``diagrams/brain.py``). Both plug into the same station ports
(``laser_scan``, ``camera_image``, ``imu``, ``wheel_encoders`` in,
``motor_command`` out); only the manual driver and the named oracles read
``ground_truth``.
"""

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Context, Diagram, DiagramBuilder

from beobot_drake.config import Scenario
from beobot_drake.diagrams.brain import Brain, MakeBrain, MakeLocalizer
from beobot_drake.diagrams.module_registry import manual_localizes, scenario_schedule
from beobot_drake.diagrams.sim_station import MakeSimStation, SimStation
from beobot_drake.diagrams.visualization import AddNavigationVisuals, NavigationVisuals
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


@dataclass
class ClosedLoop:
    diagram: Diagram
    station: SimStation
    station_system: Diagram
    trace: TimingTrace
    route: Route
    schedule: list[ScheduleEntry]
    # (route arc length reached, driver says finished) from the root context.
    progress: Callable[[Context], tuple[float, bool]]
    driver: ManualDriver | None = None
    brain: Brain | None = None
    brain_system: Diagram | None = None
    brain_log: BrainLog | None = None
    visuals: NavigationVisuals | None = None
    streams: StreamRecorder | None = None


def MakeClosedLoop(scenario: Scenario, world: LoadedWorld, *,
                   meshcat: Meshcat | None = None,
                   artifacts: VisionArtifacts | None = None,
                   frames: tuple[float, float] | None = None,
                   frames_dir: Path | None = None,
                   record_streams: bool = False,
                   trace_path: Path | None = None) -> ClosedLoop:
    """Validate the schedule, build the station and connect the driver or the brain.

    For the brain, ``frames`` = (t0, t1) records dashboard and local-map PNGs
    (Figs. 11, 13, 16) into ``frames_dir``, and ``meshcat`` also shows the
    local map, paths and particles. ``record_streams`` adds a
    ``StreamRecorder`` of the sensor and brain messages (for exports).
    With ``trace_path`` the timing trace streams to that CSV as the run goes
    (``TimingTrace``), so a long run's memory stays flat.
    """
    schedule = scenario_schedule(scenario)
    route = world.route(scenario.route)
    trace = TimingTrace(trace_path)
    station = MakeSimStation(scenario, world, trace=trace, meshcat=meshcat)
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
        diagram = _build(b)
        ctx_of = driver.GetMyContextFromRoot
        return ClosedLoop(diagram, station, station.diagram, trace, route,
                          list(schedule.values()),
                          progress=lambda root: driver.progress(ctx_of(root)), driver=driver,
                          brain_log=log, streams=streams)

    brain = MakeBrain(scenario, route, schedule, artifacts=artifacts, trace=trace,
                      sensors=_sensors(st), buildings=world.campus.building_boxes())
    br = b.AddSystem(brain.diagram)
    for name in brain.sensor_inputs:
        b.Connect(st.GetOutputPort(name), br.GetInputPort(name))
    b.Connect(br.GetOutputPort("motor_command"), st.GetInputPort("motor_command"))
    log = b.AddSystem(BrainLog(BRAIN_LOG_PERIOD))
    _connect_log(b, br, log)
    visuals = AddNavigationVisuals(
        b, brain, st, topo=world.topo, route=route,
        out_dir=frames_dir if frames is not None else None, window=frames, meshcat=meshcat,
        landmarks=artifacts.landmarks if artifacts is not None else None,
        mm_per_px=scenario.road.heading.mm_per_px)
    streams = _add_streams(b, schedule, (st, br)) if record_streams else None
    diagram = _build(b)
    goal = brain.modules["goal_manager"]

    def progress(root: Context) -> tuple[float, bool]:
        gt = st.GetOutputPort("ground_truth").Eval(st.GetMyContextFromRoot(root))
        s = route.project([gt.x, gt.y])[0]
        return s, goal.state(goal.GetMyContextFromRoot(root)).stopped

    return ClosedLoop(diagram, station, station.diagram, trace, route, list(schedule.values()),
                      progress=progress, brain=brain, brain_system=brain.diagram, brain_log=log,
                      visuals=visuals, streams=streams)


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


def _build(b: DiagramBuilder) -> Diagram:
    diagram = b.Build()
    diagram.set_name("closed_loop")
    return diagram
