"""BeobotHandles: what the station's systems need of the parsed robot (§3.2, §4).

Kept in systems/ so that the drive and the collision monitor, which take it,
need not import the diagram builder (``diagrams/robot.py``) that fills it.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.geometry import GeometryId
from pydrake.multibody.tree import Frame, ModelInstanceIndex, PlanarJoint, RigidBody


@dataclass(frozen=True)
class BeobotHandles:
    """What the station builders need from the parsed robot."""

    model_instance: ModelInstanceIndex
    body: RigidBody
    camera_frame: Frame
    lrf_frame: Frame
    low_lrf_frame: Frame
    planar_joint: PlanarJoint
    # The footprint box's proximity geometry (SceneGraph name "beobot2::footprint").
    footprint: GeometryId
