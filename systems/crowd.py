"""Pedestrians and service vehicles as a SceneGraph source (DESIGN.md "World", Table I, §4.2).

``robot_state`` is the planar pose and world-frame velocity ``[x, y, yaw, vx,
vy, wz]``. ``geometry_pose`` (a ``FramePoseVector``) goes to
``scene_graph.get_source_pose_port(source.source_id)``; ``crowd`` is the
``CrowdSnapshot`` the LRF ray cast and the collision attribution read;
``crowd_state`` is the model's flat state vector, what a camera render needs
to redraw the crowd elsewhere (``set_state``). A
periodic discrete update at ``CrowdConfig.update_period`` (30 Hz) steps
``CrowdModel``; an initialization event fills the pool around the robot's
start. The model's flat state vector is the system's discrete state, and both
outputs depend on it alone, so feedback loops through the robot build.

One frame per pool member, kept cheap because render time grows with the
geometry count and, on the software renderer, with the triangle count (40
default spheres alone cost ~25 ms a frame). A person is one low-poly mesh of
about 100 triangles (trousers, shirt in a per-person colour, head) for
perception and illustration, plus a proximity-only cylinder named
``person_<i>``; a cart is one box (``vehicle_<i>``). Inactive members are
parked 100 m below ground, so they neither render nor collide.

RenderEngineVtk draws one actor per mesh material, so a person has a single
material: its shirt, trousers and skin colours are the three texels of a 3 x 1
texture, and every face's texture coordinate sits on the centre of its
colour's texel, which any texture filter returns unblended. The texels are
sRGB-encoded because the campus's glTF switches the whole VTK scene to PBR
shading, which samples textures as sRGB; in a scene with no glTF and no
``force_to_pbr`` (Phong shading) people would render lighter than their palette.
"""

import math

import cv2
import numpy as np
from pydrake.common import MemoryFile
from pydrake.common.value import Value
from pydrake.geometry import (
    Box,
    CollisionFilterDeclaration,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    GeometrySet,
    IllustrationProperties,
    InMemoryMesh,
    Mesh,
    PerceptionProperties,
    ProximityProperties,
    RenderLabel,
    Rgba,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from beobot_drake.world.crowd import CrowdModel
from beobot_drake.world.crowd_snapshot import CrowdSnapshot
from beobot_drake.world.crowd_state import (
    P_ACTIVE,
    P_X,
    P_Y,
    PERSON_RADIUS_M,
    V_ACTIVE,
    V_X,
    V_Y,
    V_YAW,
    VEHICLE_HALF_LENGTH_M,
    VEHICLE_HALF_WIDTH_M,
)
from beobot_drake.world.world_config import CrowdConfig

PERSON_HEIGHT_M = 1.7
HEAD_RADIUS_M = 0.12
SHOULDER_Z_M = PERSON_HEIGHT_M - 2.0 * HEAD_RADIUS_M
WAIST_Z_M = 0.85
BODY_SIDES = 10
VEHICLE_HEIGHT_M = 1.8
PARK_Z_M = -100.0
PERSON_LABEL_BASE = 1000
VEHICLE_LABEL_BASE = 2000
SHIRTS = ((0.80, 0.15, 0.15), (0.15, 0.30, 0.75), (0.95, 0.85, 0.20), (0.15, 0.55, 0.25),
          (0.95, 0.95, 0.95), (0.10, 0.10, 0.12), (0.55, 0.25, 0.60), (0.95, 0.50, 0.15),
          (0.45, 0.70, 0.90), (0.55, 0.45, 0.35))
TROUSERS = ((0.12, 0.15, 0.30), (0.20, 0.20, 0.20), (0.45, 0.40, 0.30), (0.30, 0.35, 0.55))
SKINS = ((0.96, 0.80, 0.69), (0.78, 0.57, 0.44), (0.45, 0.30, 0.22))
CART_COLOUR = (0.92, 0.92, 0.88)


# Texel order of a person's texture: each face samples the centre of one texel.
PERSON_PARTS = ("shirt", "trousers", "skin")


def _person_obj() -> str:
    """OBJ text of a low-poly person standing on z = 0: prism body, 8 x 4 sphere head."""
    v: list[tuple[float, float, float]] = []
    vn: list[tuple[float, float, float]] = []
    faces: list[tuple[int, list[tuple[int, int]]]] = []
    shirt, trousers, skin = (PERSON_PARTS.index(p) for p in ("shirt", "trousers", "skin"))

    def vertex(p, n) -> tuple[int, int]:
        v.append(tuple(p))
        vn.append(tuple(np.asarray(n, dtype=float) / np.linalg.norm(n)))
        return len(v), len(vn)

    angles = 2.0 * math.pi * np.arange(BODY_SIDES) / BODY_SIDES
    for part, z0, z1 in ((trousers, 0.0, WAIST_Z_M), (shirt, WAIST_Z_M, SHOULDER_Z_M)):
        for k in range(BODY_SIDES):
            j = (k + 1) % BODY_SIDES
            ring = [(a, z) for a, z in ((angles[k], z0), (angles[j], z0), (angles[j], z1),
                                        (angles[k], z1))]
            quad = [vertex((PERSON_RADIUS_M * math.cos(a), PERSON_RADIUS_M * math.sin(a), z),
                           (math.cos(a), math.sin(a), 0.0)) for a, z in ring]
            faces += [(part, [quad[0], quad[1], quad[2]]), (part, [quad[0], quad[2], quad[3]])]
    for part, z, up in ((trousers, 0.0, -1.0), (shirt, SHOULDER_Z_M, 1.0)):
        cap = [vertex((PERSON_RADIUS_M * math.cos(a), PERSON_RADIUS_M * math.sin(a), z),
                      (0.0, 0.0, up)) for a in angles]
        for k in range(1, BODY_SIDES - 1):
            tri = [cap[0], cap[k], cap[k + 1]]
            faces.append((part, tri if up > 0 else tri[::-1]))
    centre_z = PERSON_HEIGHT_M - HEAD_RADIUS_M
    rows, cols = 4, 8
    grid = {}
    for i in range(rows + 1):
        th = math.pi * i / rows
        for k in range(cols):
            ph = 2.0 * math.pi * k / cols
            d = (math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th))
            grid[i, k] = vertex((HEAD_RADIUS_M * d[0], HEAD_RADIUS_M * d[1],
                                 centre_z + HEAD_RADIUS_M * d[2]), d)
    for i in range(rows):
        for k in range(cols):
            a, b = grid[i, k], grid[i, (k + 1) % cols]
            c, d = grid[i + 1, (k + 1) % cols], grid[i + 1, k]
            if i > 0:
                faces.append((skin, [a, d, b]))
            if i < rows - 1:
                faces.append((skin, [b, d, c]))
    lines = ["mtllib person.mtl", "usemtl person"]
    lines += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in v]
    lines += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in vn]
    # OBJ's v = 0.5 is the middle of the single texel row whichever way it is flipped.
    lines += [f"vt {(k + 0.5) / len(PERSON_PARTS):.6f} 0.5" for k in range(len(PERSON_PARTS))]
    lines += ["f " + " ".join(f"{p}/{part + 1}/{n}" for p, n in face) for part, face in faces]
    return "\n".join(lines) + "\n"


def person_colours(i: int) -> dict[str, tuple[float, float, float]]:
    """Person ``i``'s linear RGB colours in [0, 1], keyed by ``PERSON_PARTS``."""
    return {"shirt": SHIRTS[i % len(SHIRTS)], "trousers": TROUSERS[(i // 2) % len(TROUSERS)],
            "skin": SKINS[(i // 3) % len(SKINS)]}


def _person_mesh(i: int, obj: str) -> Mesh:
    """Person ``i``'s mesh: the shared shape, one material textured with its own colours."""
    colours = person_colours(i)
    linear = np.array([[colours[part] for part in PERSON_PARTS]])
    # Under PBR shading, which the campus's glTF turns on for the whole scene,
    # RenderEngineVtk samples textures as sRGB but takes Kd as linear.
    srgb = np.where(linear <= 0.0031308, 12.92 * linear, 1.055 * linear ** (1.0 / 2.4) - 0.055)
    # cv2 encodes BGR; the texture is RGB.
    ok, png = cv2.imencode(".png", np.round(255.0 * srgb[:, :, ::-1]).astype(np.uint8))
    if not ok:
        raise RuntimeError(f"person_{i}: PNG encoding of its texture {srgb} failed")
    # A name per person keeps any texture cache keyed by file name from sharing one.
    texture = f"person_{i}.png"
    mtl = f"newmtl person\nKd 1 1 1\nmap_Kd {texture}\n"
    return Mesh(InMemoryMesh(
        mesh_file=MemoryFile(obj, ".obj", f"person_{i}.obj"),
        supporting_files={"person.mtl": MemoryFile(mtl, ".mtl", f"person_{i}.mtl"),
                          texture: MemoryFile(png.tobytes(), ".png", texture)}))


def _visual(name: str, shape, z: float, label: int,
            rgba: tuple[float, float, float] | None = None) -> GeometryInstance:
    """Perception and illustration roles; ``rgba`` None keeps the mesh's own materials."""
    inst = GeometryInstance(RigidTransform([0.0, 0.0, z]), shape, name)
    perception, illustration = PerceptionProperties(), IllustrationProperties()
    if rgba is not None:
        perception.AddProperty("phong", "diffuse", Rgba(*rgba, 1.0))
        illustration.AddProperty("phong", "diffuse", Rgba(*rgba, 1.0))
    perception.AddProperty("label", "id", RenderLabel(label))
    inst.set_perception_properties(perception)
    inst.set_illustration_properties(illustration)
    return inst


class CrowdSource(LeafSystem):
    """Moves the crowd pool of ``CrowdModel`` in SceneGraph at 30 Hz (Table I, §4.2).

    .. pydrake_system::

        name: CrowdSource
        input_ports:
        - robot_state
        output_ports:
        - geometry_pose
        - crowd
        - crowd_state
    """

    def __init__(self, *, scene_graph: SceneGraph, model: CrowdModel, config: CrowdConfig,
                 seed: int) -> None:
        super().__init__()
        if not config.update_period > 0.0:
            raise ValueError(f"crowd_model.update_period = {config.update_period!r}: must be > 0")
        self.set_name("crowd")
        self._model = model
        self._period = float(config.update_period)
        self.source_id = scene_graph.RegisterSource("crowd")
        self._person_frames, self._vehicle_frames = [], []
        geometries = []
        obj = _person_obj()
        for i in range(model.pool_size):
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"person_{i}"))
            scene_graph.RegisterGeometry(self.source_id, frame, _visual(
                f"person_{i}_visual", _person_mesh(i, obj), 0.0, PERSON_LABEL_BASE + i))
            body = GeometryInstance(RigidTransform([0.0, 0.0, 0.5 * PERSON_HEIGHT_M]),
                                    Cylinder(PERSON_RADIUS_M, PERSON_HEIGHT_M), f"person_{i}")
            body.set_proximity_properties(ProximityProperties())
            geometries.append(scene_graph.RegisterGeometry(self.source_id, frame, body))
            self._person_frames.append(frame)
        for i in range(model.vehicle_pool_size):
            frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame(f"vehicle_{i}"))
            box = Box(2.0 * VEHICLE_HALF_LENGTH_M, 2.0 * VEHICLE_HALF_WIDTH_M, VEHICLE_HEIGHT_M)
            cart = _visual(f"vehicle_{i}", box, 0.5 * VEHICLE_HEIGHT_M, VEHICLE_LABEL_BASE + i,
                           CART_COLOUR)
            cart.set_proximity_properties(ProximityProperties())
            geometries.append(scene_graph.RegisterGeometry(self.source_id, frame, cart))
            self._vehicle_frames.append(frame)
        # Crowd members never need contact results among themselves.
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeWithin(GeometrySet(geometries)))
        self.geometry_ids = tuple(geometries)
        # Parking spots: far below ground and apart, so parked members never overlap.
        k = np.arange(model.pool_size + model.vehicle_pool_size)
        self._park = np.column_stack([4.0 * (k % 10), 4.0 * (k // 10), np.full(len(k), PARK_Z_M)])
        # Reused pose objects: building a RigidTransform costs ~10x more than mutating one.
        self._poses = [RigidTransform() for _ in k]

        self._robot = self.DeclareVectorInputPort("robot_state", 6)
        initial = model.initial_state(np.random.default_rng(seed))
        self._xd = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(self._period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._populate)
        ticket = {self.xd_ticket()}
        self.DeclareAbstractOutputPort("geometry_pose", lambda: Value(FramePoseVector()),
                                       self._calc_poses, prerequisites_of_calc=ticket)
        self.DeclareAbstractOutputPort("crowd", lambda: Value[object](CrowdSnapshot.empty()),
                                       self._calc_crowd, prerequisites_of_calc=ticket)
        self.DeclareStateOutputPort("crowd_state", self._xd)

    def set_state(self, context, state: np.ndarray) -> None:
        """Put the crowd in ``state`` (a ``crowd_state`` value), e.g. to render a snapshot."""
        context.get_mutable_discrete_state_vector().SetFromVector(state)

    @property
    def model(self) -> CrowdModel:
        return self._model

    def _robot_motion(self, context) -> tuple[np.ndarray, float, float]:
        x = self._robot.Eval(context)
        yaw = float(x[2])
        return np.array(x[:2]), yaw, float(x[3] * math.cos(yaw) + x[4] * math.sin(yaw))

    def _populate(self, context, discrete_state) -> None:
        xy, _, _ = self._robot_motion(context)
        state = self._model.populate(context.get_discrete_state_vector().value(), xy)
        discrete_state.get_mutable_vector().set_value(state)

    def _update(self, context, discrete_state) -> None:
        xy, yaw, v = self._robot_motion(context)
        # The update at t moves the crowd from t - period to t; its snapshot is stamped t.
        state = self._model.step(context.get_discrete_state_vector().value(), self._period,
                                 xy, yaw, v, now=context.get_time())
        discrete_state.get_mutable_vector().set_value(state)

    def _calc_poses(self, context, output) -> None:
        state = context.get_discrete_state_vector().value()
        poses = output.get_mutable_value()
        ppl, veh = self._model.people(state), self._model.vehicles(state)
        n_people = self._model.pool_size
        xyz = self._park.copy()
        on = np.concatenate([ppl[:, P_ACTIVE], veh[:, V_ACTIVE]]) > 0.5
        xy = np.vstack([ppl[:, [P_X, P_Y]], veh[:, [V_X, V_Y]]])
        xyz[on, :2], xyz[on, 2] = xy[on], 0.0
        frames = self._person_frames + self._vehicle_frames
        for k, (frame, pose) in enumerate(zip(frames, self._poses, strict=True)):
            if k >= n_people:
                yaw = veh[k - n_people, V_YAW] if on[k] else 0.0
                pose.set_rotation(RotationMatrix.MakeZRotation(yaw))
            pose.set_translation(xyz[k])
            poses.set_value(frame, pose)

    def _calc_crowd(self, context, output) -> None:
        output.set_value(self._model.snapshot(context.get_discrete_state_vector().value()))

    @staticmethod
    def AddToBuilder(builder, *, scene_graph: SceneGraph, model: CrowdModel,
                     config: CrowdConfig, seed: int) -> "CrowdSource":
        """Add a ``CrowdSource`` and connect its poses to ``scene_graph``."""
        source = builder.AddSystem(CrowdSource(scene_graph=scene_graph, model=model,
                                               config=config, seed=seed))
        builder.Connect(source.GetOutputPort("geometry_pose"),
                        scene_graph.get_source_pose_port(source.source_id))
        return source
