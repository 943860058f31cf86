"""The station's front camera: a Drake RgbdSensor sampled at 30 Hz (§3.2.1, §4).

``AddCamera`` adds the RgbdSensor (320x240 color, ``RenderEngineVtk``);
``CameraSampler`` is the TimedModule that reads its color image at the
camera's 30 Hz trigger.

The RgbdSensor renders only when its output is evaluated, so the sampler's
trigger is the only thing that renders. ``camera_image`` is an ``Image``
(uint8 (240, 320, 3)) stamped with the trigger (acquisition) time, or ``None``
before the first frame is released.
"""

from __future__ import annotations

import math
from typing import Protocol

import cv2
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    DepthRange,
    DepthRenderCamera,
    FrameId,
    RenderCameraCore,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo, ImageRgba8U, RgbdSensor

from beobot_drake.messages import Image
from beobot_drake.sensors.sensor_config import CameraConfig
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_trace import TimingTrace

# Near/far planes (m): the campus is viewed from 1.17 m up; beyond 80 m is sky.
_CLIP_NEAR, _CLIP_FAR = 0.1, 80.0
# The unused depth camera's far limit stays within what a 16-bit depth image can hold.
_DEPTH_FAR = 65.0


def camera_info(config: CameraConfig) -> CameraInfo:
    """Pinhole intrinsics; ``fov_deg`` is the lens' horizontal field of view (§4: 60 deg)."""
    fov_x = math.radians(config.fov_deg)
    fov_y = 2.0 * math.atan(math.tan(0.5 * fov_x) * config.height / config.width)
    return CameraInfo(width=config.width, height=config.height, fov_y=fov_y)


def AddCamera(builder: DiagramBuilder, scene_graph: SceneGraph, parent_frame_id: FrameId,
              X_PC: RigidTransform, config: CameraConfig, renderer_name: str) -> RgbdSensor:
    """Add a color RgbdSensor at ``X_PC`` in ``parent_frame_id`` and connect its query port.

    The sensor frame follows Drake's camera convention (+z forward, +y down):
    ``X_PC`` with rotation ``RollPitchYaw(-pi/2, 0, -pi/2)`` looks along the
    parent's +x. The depth camera exists only because RgbdSensor needs one; it
    never renders unless its port is evaluated.
    """
    core = RenderCameraCore(renderer_name, camera_info(config),
                            ClippingRange(_CLIP_NEAR, _CLIP_FAR), RigidTransform())
    sensor = builder.AddSystem(RgbdSensor(
        parent_id=parent_frame_id, X_PB=X_PC, color_camera=ColorRenderCamera(core),
        depth_camera=DepthRenderCamera(core, DepthRange(_CLIP_NEAR, _DEPTH_FAR))))
    sensor.set_name("camera_rgbd")
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    return sensor


class SnapshotRenderer(Protocol):
    """Draws the station camera's frame for a robot pose and a crowd state (RGB uint8)."""

    def render_snapshot(self, x: float, y: float, yaw: float,
                        crowd_state: np.ndarray | None) -> np.ndarray: ...


class CameraSampler(TimedModule):
    """Samples the rendered color image into an ``Image`` message at 30 Hz.

    Without a ``renderer`` it reads ``color_image`` (the station's RgbdSensor,
    which renders when read) at the trigger. With one, it reads the scene
    snapshot instead, ``robot_state`` and ``crowd_state``, and its compute
    has the renderer draw it: the same frame, but the compute (and so the
    render) may run while the simulator advances, within the camera's
    declared latency (``diagrams/render_process.py``).

    .. pydrake_system::

        name: CameraSampler
        input_ports:
        - color_image (or robot_state and crowd_state, with a renderer)
        output_ports:
        - camera_image
    """

    NAME = "camera"
    SUBSYSTEM = "station"
    OUTPUT = "camera_image"

    def __init__(self, *, config: CameraConfig, trace: TimingTrace | None = None,
                 seed: int = 0, renderer: SnapshotRenderer | None = None,
                 crowd_state_size: int = 0) -> None:
        super().__init__(timing=config.timing, model_value=None, stamped_output=False, trace=trace,
                         seed=seed)
        self._shape = (config.height, config.width)
        self._renderer = renderer
        if renderer is None:
            self.DeclareTimedAbstractInput(
                "color_image", AbstractValue.Make(ImageRgba8U(config.width, config.height)))
        else:
            self.DeclareTimedVectorInput("robot_state", 6)
            if crowd_state_size:
                self.DeclareTimedVectorInput("crowd_state", crowd_state_size)

    def compute(self, t: float, inputs: dict[str, object], memory: None,
                rng: None) -> tuple[Image, None]:
        if self._renderer is not None:
            q = inputs["robot_state"]
            rgb = self._renderer.render_snapshot(q[0], q[1], q[2], inputs.get("crowd_state"))
            return Image(stamp=t, rgb=rgb), None
        data = inputs["color_image"].data
        if data.shape[:2] != self._shape:
            raise ValueError(f"CameraSampler: color_image is {data.shape[:2]}, "
                             f"expected {self._shape} (station.camera.height/width)")
        # cv2 drops the alpha channel ~30x faster than a numpy strided copy.
        return Image(stamp=t, rgb=cv2.cvtColor(data, cv2.COLOR_RGBA2RGB)), None
