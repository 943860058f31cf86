"""Rendered pedestrians: one material per person, shirt/trousers/skin in its palette colours.

The person's colours come from a texture; the reference is the same body built
from Drake primitives with the palette colours as plain diffuse colours, rendered
by the same camera under PBR shading (the campus's glTF switches it on).
"""

import math

import numpy as np
import pytest
from pydrake.geometry import (
    ClippingRange,
    ColorRenderCamera,
    Cylinder,
    DepthRange,
    DepthRenderCamera,
    GeometryInstance,
    LightParameter,
    MakeRenderEngineVtk,
    PerceptionProperties,
    RenderCameraCore,
    RenderEngineVtkParams,
    RenderLabel,
    Rgba,
    Role,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import CameraInfo, RgbdSensor

from beobot_drake.systems.crowd import (
    HEAD_RADIUS_M,
    PERSON_HEIGHT_M,
    SHOULDER_Z_M,
    WAIST_Z_M,
    CrowdSource,
    person_colours,
)
from beobot_drake.world.crowd import CrowdModel
from beobot_drake.world.crowd_state import PERSON_RADIUS_M
from beobot_drake.world.world_config import CrowdConfig

CAMERA_Z_M = 1.17
DISTANCE_M = 4.0
WIDTH, HEIGHT = 320, 240
FOCAL_PX = 0.5 * HEIGHT / math.tan(math.radians(30.0))
POOL = 8
# Persons 0 and 7 differ in shirt, trousers and skin; +y is image left.
PEOPLE = ((0, 0.35), (7, -0.35))
# (part, centre height, (bottom, top) of a body part; None for the head).
PARTS = (("trousers", 0.5 * WAIST_Z_M, (0.0, WAIST_Z_M)),
         ("shirt", 0.5 * (WAIST_Z_M + SHOULDER_Z_M), (WAIST_Z_M, SHOULDER_Z_M)),
         ("skin", PERSON_HEIGHT_M - HEAD_RADIUS_M, None))


def camera_scene(add_geometry) -> np.ndarray:
    """RGB image of the scene ``add_geometry(builder, scene_graph)`` fills."""
    builder = DiagramBuilder()
    scene_graph = builder.AddSystem(SceneGraph())
    # From above and behind the camera: lit fronts, no specular highlight towards it.
    light = LightParameter(type="directional", direction=[1.0, 0.0, -1.0], frame="world",
                           intensity=2.0)
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams(
        backend="EGL", lights=[light], force_to_pbr=True)))
    prepare = add_geometry(builder, scene_graph)
    core = RenderCameraCore("vtk", CameraInfo(WIDTH, HEIGHT, math.radians(60.0)),
                            ClippingRange(0.1, 100.0), RigidTransform())
    camera = builder.AddSystem(RgbdSensor(
        parent_id=scene_graph.world_frame_id(),
        X_PB=RigidTransform(RollPitchYaw(-math.pi / 2, 0.0, -math.pi / 2), [0.0, 0.0, CAMERA_Z_M]),
        color_camera=ColorRenderCamera(core, False),
        depth_camera=DepthRenderCamera(core, DepthRange(0.1, 50.0))))
    builder.Connect(scene_graph.get_query_output_port(), camera.query_object_input_port())
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    if prepare is not None:
        prepare(diagram, context)
    rgb = camera.color_image_output_port().Eval(camera.GetMyContextFromRoot(context)).data
    return rgb[:, :, :3].astype(float)


def add_crowd(found: dict):
    """Persons of ``PEOPLE`` from a ``CrowdSource``; ``found`` gets its SceneGraph inspector."""

    def add(builder, scene_graph):
        model = CrowdModel([(np.array([[-100.0, 0.0], [100.0, 0.0]]), 7.0)],
                           CrowdConfig(pool_size=POOL), density_per_m=0.0)
        crowd = CrowdSource.AddToBuilder(builder, scene_graph=scene_graph, model=model,
                                         config=CrowdConfig(), seed=0)
        robot = builder.AddSystem(ConstantVectorSource(np.zeros(6)))
        builder.Connect(robot.get_output_port(), crowd.GetInputPort("robot_state"))

        def place(diagram, context):
            crowd_ctx = crowd.GetMyContextFromRoot(context)
            state = crowd_ctx.get_discrete_state_vector().value()
            for i, y in PEOPLE:
                state = model.place_person(state, i, [DISTANCE_M, y], [0.0, 0.0])
            crowd_ctx.SetDiscreteState(state)
            found["inspector"] = scene_graph.get_query_output_port().Eval(
                scene_graph.GetMyContextFromRoot(context)).inspector()

        return place

    return add


def add_reference(builder, scene_graph):
    """The same bodies as cylinders and spheres with plain diffuse palette colours."""
    source = scene_graph.RegisterSource("reference")
    for i, y in PEOPLE:
        colours = person_colours(i)
        for part, z, span in PARTS:
            shape = Sphere(HEAD_RADIUS_M) if span is None else Cylinder(
                PERSON_RADIUS_M, span[1] - span[0])
            inst = GeometryInstance(RigidTransform([DISTANCE_M, y, z]), shape, f"{part}_{i}")
            props = PerceptionProperties()
            props.AddProperty("phong", "diffuse", Rgba(*colours[part], 1.0))
            props.AddProperty("label", "id", RenderLabel(i + 1))
            inst.set_perception_properties(props)
            scene_graph.RegisterAnchoredGeometry(source, inst)


@pytest.fixture(scope="module")
def renders():
    found = {}
    people = camera_scene(add_crowd(found))
    return people, camera_scene(add_reference), found["inspector"]


def pixel(y: float, z: float, depth: float) -> tuple[int, int]:
    """(row, column) of the world point (depth, y, z) seen by the forward camera."""
    return (round(0.5 * HEIGHT + FOCAL_PX * (CAMERA_Z_M - z) / depth),
            round(0.5 * WIDTH - FOCAL_PX * y / depth))


@pytest.mark.parametrize("i,y", PEOPLE)
@pytest.mark.parametrize("part,z,span", PARTS)
def test_part_renders_in_its_palette_colour(renders, i, y, part, z, span):
    people, reference, _ = renders
    # The surface point facing the camera: the body's front, or the head's.
    radius = PERSON_RADIUS_M if span else HEAD_RADIUS_M
    row, col = pixel(y, z, DISTANCE_M - radius)

    def patch(image):
        return np.median(image[row - 2:row + 3, col - 2:col + 3].reshape(-1, 3), axis=0)

    seen, expected = patch(people), patch(reference)
    # The reference must itself be lit and coloured for the comparison to mean anything.
    assert expected.max() > 60.0 and np.ptp(expected) > 10.0, (part, expected)
    # Head: Drake's smooth sphere against the 8 x 4 facets' interpolated normals.
    tolerance = 4.0 if span else 8.0
    assert np.abs(seen - expected).max() <= tolerance, (part, seen, expected)


def test_each_person_is_one_material(renders):
    inspector = renders[2]
    frames = [f for f in inspector.GetAllFrameIds()
              if inspector.GetName(f).startswith("person_")]
    assert len(frames) == POOL
    textures = set()
    for frame in frames:
        (visual,) = inspector.GetGeometries(frame, Role.kPerception)
        mesh = inspector.GetShape(visual).source().in_memory()
        supporting = mesh.supporting_files
        mtl = supporting["person.mtl"].contents().decode()
        assert mesh.mesh_file.contents().decode().count("usemtl") == 1
        assert mtl.count("newmtl") == 1
        (texture,) = set(supporting) - {"person.mtl"}
        assert f"map_Kd {texture}" in mtl
        textures.add(texture)
    # Distinct names: no renderer may share one person's texture with another.
    assert len(textures) == len(frames)
