"""Register the campus with a MultibodyPlant / SceneGraph (DESIGN.md "World", "Building the scene").

Visual: the merged glTF meshes named in ``campus.yaml`` (ground plane
included), anchored to the world body with perception and illustration roles,
so the camera and Meshcat draw the same textured scene. Collision: one
anchored box or cylinder per static footprint (buildings, trunks, poles,
benches, racks, cans, planters, fountain), proximity role only (never
rendered), matching the LRF footprints exactly and named after their owner so
that a collision can be attributed. No ground collision geometry: collisions
count obstacles only.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryId,
    GeometryInstance,
    IllustrationProperties,
    MakeRenderEngineVtk,
    Mesh,
    PerceptionProperties,
    ProximityProperties,
    RenderEngineVtkParams,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.plant import MultibodyPlant

from beobot_drake.world.campus_spec import BoxFootprint, Campus
from beobot_drake.world.lighting import lighting_preset


@dataclass(frozen=True)
class CampusScene:
    """What ``AddCampusToScene`` registered."""

    visual_ids: list[GeometryId]
    # Collision geometry id -> owner id (building or obstacle id in campus.yaml).
    collision_owner: dict[GeometryId, str]
    render_params: RenderEngineVtkParams


def MakeCampusRenderEngineParams(lighting: str, shadows: bool = False) -> RenderEngineVtkParams:
    """RenderEngineVtk (EGL backend) parameters with the preset's lights and sky color."""
    preset = lighting_preset(lighting)
    return RenderEngineVtkParams(backend="EGL", lights=preset.lights,
                                 default_clear_color=list(preset.background),
                                 cast_shadows=shadows)


def AddCampusToScene(plant: MultibodyPlant, campus: Campus, *, lighting: str,
                     scene_graph: SceneGraph, shadows: bool = False,
                     renderer_name: str = "campus_vtk") -> CampusScene:
    """Register the campus (before ``plant.Finalize()``) and add its VTK renderer.

    Visuals are anchored to the plant's world body. Collision geometry goes to
    ``scene_graph`` under its own source "campus", not to the plant: a
    continuous MultibodyPlant that owns collision geometry would add penalty
    contact forces (collisions here are only counted, DESIGN.md "Collisions").
    The renderer ``renderer_name`` uses ``MakeCampusRenderEngineParams(lighting)``
    (skipped if that name is already taken); cameras must use that name.
    """
    params = MakeCampusRenderEngineParams(lighting, shadows)
    world = plant.world_body()
    visual_ids = []
    for mesh in campus.meshes:
        inst = GeometryInstance(RigidTransform(), Mesh(str(mesh)), f"campus/{mesh.stem}")
        inst.set_illustration_properties(IllustrationProperties())
        inst.set_perception_properties(PerceptionProperties())
        visual_ids.append(plant.RegisterVisualGeometry(world, inst))
    source = scene_graph.RegisterSource("campus")
    owners: dict[GeometryId, str] = {}
    boxes, circles = campus.footprints()
    for i, fp in enumerate([*boxes, *circles]):
        height = fp.z_max - fp.z_min
        z = (fp.z_min + fp.z_max) / 2
        if isinstance(fp, BoxFootprint):
            shape = Box(2 * fp.hx, 2 * fp.hy, height)
            pose = RigidTransform(RollPitchYaw(0.0, 0.0, fp.yaw), [fp.cx, fp.cy, z])
        else:
            shape = Cylinder(fp.r, height)
            pose = RigidTransform([fp.cx, fp.cy, z])
        gid = scene_graph.RegisterAnchoredGeometry(
            source, GeometryInstance(pose, shape, f"campus/{fp.owner}/{i}"))
        scene_graph.AssignRole(source, gid, ProximityProperties())
        owners[gid] = fp.owner
    if not scene_graph.HasRenderer(renderer_name):
        scene_graph.AddRenderer(renderer_name, MakeRenderEngineVtk(params))
    return CampusScene(visual_ids, owners, params)
