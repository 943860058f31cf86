"""Station sensor speed: ms per LRF scan and per rendered camera frame.

DESIGN.md "pydrake 1.51.1 facts": the design measured 2.8 ms for a 1081-beam
ray cast against 100 boxes and 20 circles, and about 4.5 ms for a 320x240
color frame of a 70-object scene. ``run()`` measures both on this machine on a
campus-like street: buildings and benches along both sides, trees, and a crowd
of 40 pedestrians around the robot.
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryInstance,
    LightParameter,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderEngineVtkParams,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.sensors.lrf_model import LrfModel
from beobot_drake.sensors.sensor_config import CameraConfig, LrfConfig
from beobot_drake.systems.camera import AddCamera


def _street(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """100 boxes and 20 tree circles along a 60 m street, 40 people near the robot."""
    side = np.where(rng.random(100) < 0.5, -1.0, 1.0)
    boxes = np.column_stack([rng.uniform(-30, 30, 100), side * rng.uniform(4, 25, 100),
                             rng.uniform(-0.3, 0.3, 100), rng.uniform(0.5, 8, 100),
                             rng.uniform(0.3, 5, 100)])
    trees = np.column_stack([rng.uniform(-30, 30, 20), np.where(rng.random(20) < 0.5, -3, 3),
                             rng.uniform(0.15, 0.4, 20)])
    people = np.column_stack([rng.uniform(-15, 15, 40), rng.uniform(-2.5, 2.5, 40),
                              np.full(40, 0.25)])
    people = people[np.hypot(people[:, 0], people[:, 1]) > 1.0]   # not on the robot
    return boxes, trees, people


def _median_ms(fn, n: int) -> float:
    times = []
    for _ in range(n):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return 1e3 * float(np.median(times))


def lrf_ms(n: int = 100) -> float:
    """Median ms per noisy 1081-beam scan among 100 boxes + 20 trees + 40 people."""
    rng = np.random.default_rng(0)
    boxes, trees, people = _street(rng)
    circles = np.vstack([trees, people])
    model = LrfModel(LrfConfig())
    return _median_ms(lambda: model.scan([0.0, 0.0], 0.1, boxes, circles, rng), n)


def camera_ms(n: int = 30) -> float:
    """Median ms per RgbdSensor 320x240 color frame of a 60-geometry scene (VTK, EGL)."""
    rng = np.random.default_rng(0)
    b = DiagramBuilder()
    sg = b.AddSystem(SceneGraph())
    light = LightParameter(type="directional", direction=[0.4, 0.3, -1.0], intensity=1.0,
                           frame="world")
    sg.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(backend="EGL",
                                                                   lights=[light])))
    source = sg.RegisterSource("bench")
    shapes = [(Box(80, 80, 0.1), [0, 0, -0.05])]
    shapes += [(Box(*rng.uniform(1, 8, 3)), [*rng.uniform(-30, 30, 2), 2.0]) for _ in range(39)]
    shapes += [(Cylinder(0.3, 4.0), [*rng.uniform(-30, 30, 2), 2.0]) for _ in range(20)]
    for i, (shape, xyz) in enumerate(shapes):
        inst = GeometryInstance(RigidTransform(xyz), shape, f"g{i}")
        props = PerceptionProperties()
        props.AddProperty("phong", "diffuse", Rgba(*rng.uniform(0.2, 0.9, 3), 1.0))
        inst.set_perception_properties(props)
        sg.RegisterAnchoredGeometry(source, inst)
    X_PC = RigidTransform(RollPitchYaw(-np.pi / 2, 0.0, -np.pi / 2), [0.0, 0.0, 1.17])
    rgbd = AddCamera(b, sg, sg.world_frame_id(), X_PC, CameraConfig(), "vtk")
    diagram = b.Build()
    ctx = diagram.CreateDefaultContext()
    sensor_ctx = rgbd.GetMyContextFromRoot(ctx)
    port = rgbd.color_image_output_port()
    port.Eval(sensor_ctx)                                  # first frame builds the pipeline

    def frame() -> None:
        ctx.SetTime(ctx.get_time() + 1.0 / 30.0)           # invalidates the cached image
        port.Eval(sensor_ctx)

    return _median_ms(frame, n)


def run() -> dict:
    """Benchmark results: ms per LRF scan and per camera frame."""
    return {"lrf_scan_ms": round(lrf_ms(), 3), "camera_frame_ms": round(camera_ms(), 3)}


if __name__ == "__main__":
    print(run())
