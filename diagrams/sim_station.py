"""The simulated station: plant, campus, crowd and sensors behind the port contract.

DESIGN.md "Station and brain ports": the sim station exports exactly the
ports the hardware station will (``camera_image``, ``laser_scan``,
``low_laser_scan``, ``imu``, ``wheel_encoders`` out, ``motor_command`` in) plus the sim-only
``ground_truth``. One geometry source, the campus spec, feeds the renderer
(merged glTF), the LRF (footprint index) and the collision checks; the crowd
source feeds all three too.

.. pydrake_system::

    name: SimStation
    input_ports:
    - motor_command
    output_ports:
    - camera_image
    - laser_scan
    - low_laser_scan
    - imu
    - wheel_encoders
    - ground_truth
    - robot_state
    - crowd
    - collision_counts
    - safety_status

Every sensor port passes the safety layer of ``diagrams/station_safety.py``
(the scenario's faults, then the plausibility gate), and ``motor_command``
the ``SafetyWatchdog`` before the drive (issue 14).
"""

from dataclasses import dataclass

import cv2
from pydrake.geometry import (
    CollisionFilterDeclaration,
    GeometrySet,
    Meshcat,
)
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.lcm import ApplyLcmBusConfig
from pydrake.visualization import ApplyVisualizationConfig

from beobot_drake.config import Scenario
from beobot_drake.diagrams.campus_scene import AddCampusToScene
from beobot_drake.diagrams.render_process import RenderProcess
from beobot_drake.diagrams.robot import AddBeobot, BeobotHandles, camera_mount
from beobot_drake.diagrams.station_safety import StationSafety
from beobot_drake.systems.camera import AddCamera, CameraSampler
from beobot_drake.systems.collision_monitor import CollisionMonitor
from beobot_drake.systems.crowd import CrowdSource
from beobot_drake.systems.encoders import WheelEncoders
from beobot_drake.systems.ground_truth import GroundTruthLog, GroundTruthSource
from beobot_drake.systems.imu import ImuSensor
from beobot_drake.systems.lrf import LaserScanner, LowLaserScanner
from beobot_drake.systems.wheelchair_drive import WheelchairDrive
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.collision_log import CollisionLog
from beobot_drake.world.crowd import CrowdModel
from beobot_drake.world.lighting import lighting_or_table1
from beobot_drake.world.loaded_world import LoadedWorld

RENDERER = "campus_vtk"


@dataclass
class SimStation:
    """The station diagram and the handles a runner needs."""

    diagram: Diagram
    handles: BeobotHandles
    collision_log: CollisionLog
    ground_truth_log: GroundTruthLog
    lighting: str
    # Worker processes of the station (the camera render); ``close`` ends them.
    workers: tuple[RenderProcess, ...] = ()
    # The faults, the watchdog's status log and the missing required sensors.
    safety: StationSafety | None = None
    # The timing trace the sensors record to (the loop's, ``MakeLoop``).
    trace: TimingTrace | None = None

    def close(self) -> None:
        for worker in self.workers:
            worker.close()

    def start_workers(self) -> None:
        """Start the worker processes (they set up while the caller goes on)."""
        for worker in self.workers:
            worker.start()

    def wait_ready(self) -> None:
        """Block until every worker process is ready to serve (starting it if needed)."""
        for worker in self.workers:
            worker.wait_ready()

    def worker_peak_rss_mb(self) -> float:
        return sum(w.peak_rss_mb() for w in self.workers)

    def worker_cpu_s(self) -> float:
        """CPU seconds the worker processes have used so far."""
        return sum(w.cpu_s() for w in self.workers)


def renders_in_worker(scenario: Scenario) -> bool:
    """The camera renders in a worker process: parallel executor and a latency to hide it in."""
    lat = scenario.station.camera.timing.latency
    return (scenario.sim.executor == "parallel" and lat.kind != "measured"
            and lat.min_bound() >= scenario.sim.parallel_min_latency)


def MakeSimStation(scenario: Scenario, world: LoadedWorld, *, trace: TimingTrace | None,
                   meshcat: Meshcat | None = None) -> SimStation:
    """Build the sim station for ``scenario`` on ``world``."""
    seed = scenario.random_seed
    st = scenario.station
    # The renderer (Mesa llvmpipe) rasterizes on every core while the brain waits for the
    # frame; OpenCV's worker threads only compete with it on the brain's small images.
    cv2.setNumThreads(1)
    b = DiagramBuilder()
    # Faults, sensor gates and the watchdog (issue 14): diagrams/station_safety.py.
    safety = StationSafety(b, scenario)
    plant, scene_graph = AddMultibodyPlant(scenario.sim.plant, b)
    handles = AddBeobot(plant, scene_graph, st.drive)
    lighting = lighting_or_table1(scenario.world.lighting, scenario.route, scenario.crowd)
    campus = AddCampusToScene(plant, world.campus, lighting=lighting, scene_graph=scene_graph,
                              shadows=scenario.world.shadows, renderer_name=RENDERER)
    plant.Finalize()
    state = plant.get_state_output_port(handles.model_instance)

    drive = WheelchairDrive.AddToBuilder(b, plant=plant, handles=handles, config=st.drive,
                                        seed=seed, max_step=scenario.sim.simulator.max_step_size)
    crowd_model = CrowdModel.from_config(world.topo.road_polylines(), scenario.crowd_model,
                                         scenario.route, scenario.crowd)
    crowd = CrowdSource.AddToBuilder(b, scene_graph=scene_graph, model=crowd_model,
                                     config=scenario.crowd_model, seed=seed)
    b.Connect(state, crowd.GetInputPort("robot_state"))
    # Only the robot's contacts are counted: skip people brushing benches and trees.
    scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeBetween(
        GeometrySet(list(crowd.geometry_ids)), GeometrySet(list(campus.collision_owner))))

    log = CollisionLog()
    monitor = CollisionMonitor.AddToBuilder(b, plant=plant, scene_graph=scene_graph,
                                            handles=handles, log=log,
                                            period=scenario.sim.collision_period)

    workers: list[RenderProcess] = []
    if st.camera.enabled and renders_in_worker(scenario):
        # The frame is drawn from a snapshot in a worker process, within the latency.
        workers.append(RenderProcess(scenario))
        size = crowd.GetOutputPort("crowd_state").size()
        sampler = b.AddSystem(CameraSampler(config=st.camera, trace=trace, seed=seed,
                                            renderer=workers[0], crowd_state_size=size))
        b.Connect(state, sampler.GetInputPort("robot_state"))
        b.Connect(crowd.GetOutputPort("crowd_state"), sampler.GetInputPort("crowd_state"))
        safety.export(sampler.GetOutputPort("camera_image"), "camera_image")
    elif st.camera.enabled:
        camera_frame = plant.GetBodyFrameIdOrThrow(handles.body.index())
        rgbd = AddCamera(b, scene_graph, camera_frame, camera_mount(handles), st.camera,
                         RENDERER)
        sampler = b.AddSystem(CameraSampler(config=st.camera, trace=trace, seed=seed))
        b.Connect(rgbd.color_image_output_port(), sampler.GetInputPort("color_image"))
        safety.export(sampler.GetOutputPort("camera_image"), "camera_image")

    # The LRF at 0.60 m (§4) and the low laser at 0.25 m (issue 17), each on its frame.
    for scanner, lrf_cfg, frame in ((LaserScanner, st.lrf, handles.lrf_frame),
                                    (LowLaserScanner, st.low_lrf, handles.low_lrf_frame)):
        if not lrf_cfg.enabled:
            continue
        lrf_x = frame.GetFixedPoseInBodyFrame().translation()
        lrf = b.AddSystem(scanner(config=lrf_cfg, footprints=world.footprints,
                                  mount_x=float(lrf_x[0]), mount_z=float(lrf_x[2]),
                                  trace=trace, seed=seed))
        b.Connect(state, lrf.GetInputPort("robot_state"))
        b.Connect(crowd.GetOutputPort("crowd"), lrf.GetInputPort("crowd"))
        safety.export(lrf.GetOutputPort(scanner.OUTPUT), scanner.OUTPUT)

    imu = b.AddSystem(ImuSensor(config=st.imu, trace=trace, seed=seed))
    b.Connect(state, imu.GetInputPort("robot_state"))
    safety.export(imu.GetOutputPort("imu"), "imu")

    enc = b.AddSystem(WheelEncoders(config=st.encoders, seed=seed))
    b.Connect(drive.GetOutputPort("wheel_angles"), enc.GetInputPort("wheel_angles"))
    safety.export(enc.GetOutputPort("wheel_encoders"), "wheel_encoders")

    safety.connect_command(drive.GetInputPort("motor_command"))

    gt = b.AddSystem(GroundTruthSource())
    b.Connect(state, gt.GetInputPort("robot_state"))
    b.ExportOutput(gt.GetOutputPort("ground_truth"), "ground_truth")
    gt_log = b.AddSystem(GroundTruthLog(scenario.sim.ground_truth_period))
    b.Connect(state, gt_log.GetInputPort("robot_state"))
    b.ExportOutput(state, "robot_state")
    b.ExportOutput(crowd.GetOutputPort("crowd"), "crowd")
    b.ExportOutput(monitor.GetOutputPort("collision_counts"), "collision_counts")

    if meshcat is not None:
        # Drake's visualizers on the caller's Meshcat (start_meshcat: localhost unless told),
        # their LCM bus a no-op: a run publishes nothing on LCM.
        viz = scenario.visualization
        ApplyVisualizationConfig(viz, b, lcm_buses=ApplyLcmBusConfig({viz.lcm_bus: None}, b),
                                 plant=plant, scene_graph=scene_graph, meshcat=meshcat)

    diagram = b.Build()
    diagram.set_name("sim_station")
    return SimStation(diagram, handles, log, gt_log, lighting, tuple(workers), safety, trace)
