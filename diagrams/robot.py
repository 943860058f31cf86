"""Beobot 2.0 in a MultibodyPlant (DESIGN.md "Plant and sensors").

``models/beobot2.sdf`` holds the wheelchair base (§3.2: 60 x 60 cm) with the
camera (1.17 m) and LRF (0.60 m) frames of §4. A PlanarJoint world -> chassis
carries it (x, y, yaw). PlanarJoint cannot take a JointActuator, so
``WheelchairDrive`` drives it through the plant's applied generalized force.

The SDF's footprint ``<collision>`` is registered with SceneGraph directly, on
the chassis frame, not through the plant: the plant must own no collision
geometry. A continuous MultibodyPlant with collision geometry computes penalty
contact forces (the sim has no contact dynamics; CollisionMonitor only counts
overlaps) and throws when its geometry touches geometry of another source,
such as the crowd's people. The same holds for the world's static geometry:
register it with SceneGraph, not with ``plant.RegisterCollisionGeometry``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
from pydrake.geometry import Box, GeometryInstance, ProximityProperties, SceneGraph
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import PlanarJoint
from pydrake.systems.framework import Context

from beobot_drake.models import model_path
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.systems.beobot_handles import BeobotHandles

BEOBOT_SDF = model_path("beobot2.sdf")
MODEL_NAME = "beobot2"
CHASSIS = "chassis"
PLANAR_JOINT = "planar"
FOOTPRINT = "footprint"


def _floats(element: ET.Element | None, what: str, count: int) -> list[float]:
    values = [] if element is None or element.text is None else element.text.split()
    if len(values) != count:
        raise ValueError(f"{BEOBOT_SDF}: {what} needs {count} numbers, got {values!r}")
    return [float(v) for v in values]


def _load_sdf(drive: DriveConfig | None) -> tuple[str, RigidTransform, list[float]]:
    """The SDF text without its footprint collision, plus the footprint's pose and size.

    With ``drive``, the chassis mass and inertia follow it; the inertia tensor
    is scaled uniformly to the new Izz, which keeps it physically valid.
    """
    root = ET.parse(BEOBOT_SDF).getroot()
    link = root.find(f"./model/link[@name='{CHASSIS}']")
    collision = None if link is None else link.find(f"./collision[@name='{FOOTPRINT}']")
    if collision is None:
        raise ValueError(f"{BEOBOT_SDF}: no <collision name='{FOOTPRINT}'> in link {CHASSIS!r}")
    x, y, z, roll, pitch, yaw = _floats(collision.find("pose"), "footprint <pose>", 6)
    size = _floats(collision.find("./geometry/box/size"), "footprint <box><size>", 3)
    link.remove(collision)
    if drive is not None:
        inertial = link.find("inertial")
        inertial.find("mass").text = repr(float(drive.mass))
        tensor = inertial.find("inertia")
        scale = drive.yaw_inertia / float(tensor.find("izz").text)
        for element in tensor:
            element.text = repr(float(element.text) * scale)
    pose = RigidTransform(RollPitchYaw(roll, pitch, yaw), [x, y, z])
    return ET.tostring(root, encoding="unicode"), pose, size


def AddBeobot(
    plant: MultibodyPlant, scene_graph: SceneGraph, drive: DriveConfig | None = None
) -> BeobotHandles:
    """Parse Beobot 2.0 into ``plant`` (before Finalize) on a world -> chassis PlanarJoint.

    ``plant`` must already be registered with ``scene_graph``. With ``drive``,
    the chassis mass and yaw inertia follow ``drive.mass`` and
    ``drive.yaw_inertia``; without it, the SDF's 150 kg and 12 kg m^2 (the
    DriveConfig defaults).
    """
    source = plant.get_source_id()
    if source is None:
        raise ValueError("AddBeobot: plant is not registered as a SceneGraph source")
    text, footprint_pose, size = _load_sdf(drive)
    (instance,) = Parser(plant).AddModelsFromString(text, "sdf")
    body = plant.GetBodyByName(CHASSIS, instance)
    joint = plant.AddJoint(
        PlanarJoint(PLANAR_JOINT, plant.world_frame(), body.body_frame(), np.zeros(3))
    )
    footprint = scene_graph.RegisterGeometry(
        source, plant.GetBodyFrameIdOrThrow(body.index()),
        GeometryInstance(footprint_pose, Box(*size), f"{MODEL_NAME}::{FOOTPRINT}"))
    scene_graph.AssignRole(source, footprint, ProximityProperties())
    return BeobotHandles(
        model_instance=instance,
        body=body,
        camera_frame=plant.GetFrameByName("camera", instance),
        lrf_frame=plant.GetFrameByName("lrf", instance),
        low_lrf_frame=plant.GetFrameByName("low_lrf", instance),
        planar_joint=joint,
        footprint=footprint,
    )


def set_start_pose(
    plant: MultibodyPlant, context: Context, x: float, y: float, yaw: float
) -> None:
    """Place the robot at rest at (x, y, yaw) in the plant's ``context``."""
    instance = plant.GetModelInstanceByName(MODEL_NAME)
    joint = plant.GetJointByName(PLANAR_JOINT, instance)
    joint.set_pose(context, np.array([x, y]), yaw)
    joint.set_translational_velocity(context, np.zeros(2))
    joint.set_angular_velocity(context, 0.0)


def camera_mount(handles: BeobotHandles) -> RigidTransform:
    """The camera sensor pose in the chassis frame, in Drake's camera convention.

    Drake cameras look along +z with +y down; rolling by -pi/2 and yawing by
    -pi/2 makes the sensor look along the chassis' +x (REP-103 forward).
    """
    return handles.camera_frame.GetFixedPoseInBodyFrame() @ RigidTransform(
        RollPitchYaw(-np.pi / 2, 0.0, -np.pi / 2), [0, 0, 0])

