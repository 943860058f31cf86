"""Render the station camera at chosen robot poses, without driving there.

The training drive (§4.1), the perception tests and the benchmarks need
frames at known poses along a route. ``PoseRenderer`` builds the same scene
as the sim station (campus, robot body, optional crowd, the 320x240 camera
on its §4 mount) but no drive: the robot is placed where asked, the crowd
(if any) walks on in simulated time, and the camera port is evaluated.

``render_snapshot`` instead draws the crowd in a given state (the sim
station's ``crowd_state``): ``PoseRenderer.for_station(scenario, world)``
builds the station's own scene (lighting, shadows, crowd pool), so a frame
rendered from a snapshot of the station's robot pose and crowd state is the
station camera's frame at that instant. This is what lets the camera render
in a worker process (``diagrams/render_process.py``, DESIGN.md "Parallel
execution").
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.config import Scenario, SimConfig
from beobot_drake.diagrams.campus_scene import AddCampusToScene
from beobot_drake.diagrams.robot import AddBeobot, camera_mount, set_start_pose
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.sensors.sensor_config import CameraConfig
from beobot_drake.systems.camera import AddCamera
from beobot_drake.systems.crowd import CrowdSource
from beobot_drake.world.crowd import CrowdModel
from beobot_drake.world.lighting import lighting_or_table1
from beobot_drake.world.loaded_world import LoadedWorld
from beobot_drake.world.world_config import CrowdConfig

_RENDERER = "pose_renderer_vtk"


class PoseRenderer:
    """Camera frames (uint8 (240, 320, 3)) at robot poses (x, y, yaw) on ``world``.

    ``crowd`` is a Table I level ("low", "high") for ``route``'s density, or
    None for an empty campus; ``seed`` seeds the crowd.
    """

    def __init__(self, world: LoadedWorld, *, lighting: str, camera: CameraConfig | None = None,
                 crowd: str | None = None, route: str = "ATHL",
                 crowd_config: CrowdConfig | None = None, seed: int = 0,
                 shadows: bool = False, drive: DriveConfig | None = None) -> None:
        cam = camera or CameraConfig()
        b = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(SimConfig().plant, b)
        handles = AddBeobot(plant, scene_graph, drive)
        AddCampusToScene(plant, world.campus, lighting=lighting, scene_graph=scene_graph,
                         shadows=shadows, renderer_name=_RENDERER)
        plant.Finalize()
        body_frame = plant.GetBodyFrameIdOrThrow(handles.body.index())
        sensor = AddCamera(b, scene_graph, body_frame, camera_mount(handles), cam, _RENDERER)
        self._crowd = None
        if crowd is not None:
            cfg = crowd_config or CrowdConfig()
            model = CrowdModel.from_config(world.topo.road_polylines(), cfg, route, crowd)
            source = CrowdSource.AddToBuilder(b, scene_graph=scene_graph, model=model,
                                              config=cfg, seed=seed)
            b.Connect(plant.get_state_output_port(handles.model_instance),
                      source.GetInputPort("robot_state"))
            self._crowd = source
        self._diagram = b.Build()
        self._plant = plant
        self._port = sensor.color_image_output_port()
        self._sensor = sensor
        self._simulator = Simulator(self._diagram)
        self._context = self._simulator.get_mutable_context()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._initialized = False
        self._image_shape = (cam.height, cam.width, 3)

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """(H, W, 3) of every frame."""
        return self._image_shape

    def render(self, x: float, y: float, yaw: float, t: float | None = None) -> np.ndarray:
        """The frame seen from (x, y, yaw); ``t`` (s, increasing) advances the crowd first."""
        set_start_pose(self._plant, self._plant_context, x, y, yaw)
        if not self._initialized:
            self._simulator.Initialize()
            self._initialized = True
        if t is not None and t > self._context.get_time():
            self._simulator.AdvanceTo(t)
            set_start_pose(self._plant, self._plant_context, x, y, yaw)
        return self._frame()

    def render_snapshot(self, x: float, y: float, yaw: float,
                        crowd_state: np.ndarray | None) -> np.ndarray:
        """The frame seen from (x, y, yaw) with the crowd in ``crowd_state`` (no time passes)."""
        set_start_pose(self._plant, self._plant_context, x, y, yaw)
        if crowd_state is not None:
            if self._crowd is None:
                raise ValueError("PoseRenderer.render_snapshot: a crowd_state was given, but "
                                 "this renderer was built without a crowd")
            self._crowd.set_state(self._crowd.GetMyMutableContextFromRoot(self._context),
                                  np.asarray(crowd_state, dtype=float))
        return self._frame()

    def _frame(self) -> np.ndarray:
        sensor_context = self._sensor.GetMyContextFromRoot(self._context)
        rgba = self._port.Eval(sensor_context).data
        return np.ascontiguousarray(rgba[:, :, :3])

    @staticmethod
    def for_station(scenario: Scenario, world: LoadedWorld) -> PoseRenderer:
        """The sim station camera's scene for ``scenario`` (for ``render_snapshot``)."""
        lighting = lighting_or_table1(scenario.world.lighting, scenario.route, scenario.crowd)
        return PoseRenderer(world, lighting=lighting,
                            camera=scenario.station.camera, crowd=scenario.crowd,
                            route=scenario.route, crowd_config=scenario.crowd_model,
                            seed=scenario.random_seed, shadows=scenario.world.shadows,
                            drive=scenario.station.drive)
