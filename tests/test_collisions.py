"""Collision counting: pure fault attribution, and SceneGraph runs with the real plant."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    ProximityProperties,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantValueSource

from beobot_drake.config import SimConfig
from beobot_drake.diagrams.robot import AddBeobot
from beobot_drake.messages import MotorCommand
from beobot_drake.plant.drive_config import DriveConfig
from beobot_drake.systems.collision_monitor import CollisionMonitor
from beobot_drake.systems.wheelchair_drive import WheelchairDrive
from beobot_drake.world.collision_log import (
    CollisionLog,
    Contact,
    contact_kind,
    robot_at_fault,
)

# ---- pure -------------------------------------------------------------------

AHEAD = Contact(key=1, name="wall", point=(0.3, 0.0), normal=(1.0, 0.0))


def test_kinds_from_scoped_names():
    assert contact_kind("person_3") == "person"
    assert contact_kind("crowd::vehicle_0") == "vehicle"
    assert contact_kind("campus::building_7") == "static"
    assert contact_kind("my_person_3") == "static"


def test_fault_needs_motion_toward_the_contact():
    pose = (0.0, 0.0, 0.0)
    assert robot_at_fault(pose, (0.5, 0.0, 0.0), AHEAD)
    assert not robot_at_fault(pose, (-0.5, 0.0, 0.0), AHEAD)
    assert not robot_at_fault(pose, (0.04, 0.0, 0.0), AHEAD)
    assert not robot_at_fault(pose, (0.0, 0.5, 0.0), AHEAD)
    # Turning in place sweeps the front-left corner into a wall on the left.
    corner = Contact(key=2, name="wall", point=(0.3, 0.3), normal=(0.0, 1.0))
    assert robot_at_fault(pose, (0.0, 0.0, 1.0), corner)
    assert not robot_at_fault(pose, (0.0, 0.0, -1.0), corner)
    # A vertical normal (low obstacle) falls back to centre -> contact point.
    low = Contact(key=3, name="curb", point=(0.3, 0.0), normal=(0.0, 0.0))
    assert robot_at_fault(pose, (0.5, 0.0, 0.0), low)


def test_log_counts_each_onset_once():
    log = CollisionLog()
    still = ((0.0, 0.0, 0.0), (0.5, 0.0, 0.0))
    person = Contact(key=9, name="person_0", point=(0.3, 0.1), normal=(1.0, 0.0))
    current, new = log.observe(0.0, frozenset(), [AHEAD, AHEAD], *still)
    assert len(new) == 1 and current == frozenset({1})
    current, new = log.observe(0.05, current, [AHEAD, person], *still)
    assert [e.other for e in new] == ["person_0"]
    current, new = log.observe(0.10, current, [], *still)
    assert new == [] and current == frozenset()
    current, new = log.observe(0.15, current, [AHEAD], (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert len(new) == 1 and not new[0].robot_at_fault
    assert log.count() == 3
    assert log.count(robot_at_fault=True) == 2
    assert log.count(kind="person") == 1
    assert log.count(kind="static", robot_at_fault=False) == 1
    with pytest.raises(ValueError, match="kind = 'tree'"):
        log.count(kind="tree")


# ---- SceneGraph runs ------------------------------------------------------------

class WalkingPerson(LeafSystem):
    """A crowd-like SceneGraph source: one cylinder ``person_0`` walking along -x."""

    def __init__(self, scene_graph, x0: float, speed: float):
        super().__init__()
        self.source_id = scene_graph.RegisterSource("test_crowd")
        self._frame = scene_graph.RegisterFrame(self.source_id, GeometryFrame("person_0"))
        geometry = scene_graph.RegisterGeometry(
            self.source_id, self._frame,
            GeometryInstance(RigidTransform([0.0, 0.0, 0.85]), Cylinder(0.25, 1.7), "person_0"))
        scene_graph.AssignRole(self.source_id, geometry, ProximityProperties())
        self._x0, self._speed = x0, speed
        self.DeclareAbstractOutputPort(
            "geometry_pose", lambda: AbstractValue.Make(FramePoseVector()), self._calc,
            prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        poses = FramePoseVector()
        poses.set_value(self._frame,
                        RigidTransform([self._x0 - self._speed * context.get_time(), 0.0, 0.0]))
        output.set_value(poses)


def _run(v: float, boxes: list[tuple[float, float]], person_x0: float | None = None,
         duration: float = 10.0) -> tuple[CollisionLog, np.ndarray]:
    """Drive straight along +x at ``v`` past 1 m anchored boxes centred at ``boxes``."""
    sim_cfg, drive_cfg = SimConfig(), DriveConfig()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    handles = AddBeobot(plant, scene_graph, drive_cfg)
    world = scene_graph.RegisterSource("test_world")
    for i, (bx, by) in enumerate(boxes):
        box = scene_graph.RegisterAnchoredGeometry(world, GeometryInstance(
            RigidTransform([bx, by, 0.5]), Box(1.0, 1.0, 1.0), f"box_{i}"))
        scene_graph.AssignRole(world, box, ProximityProperties())
    plant.Finalize()
    drive = WheelchairDrive.AddToBuilder(builder, plant=plant, handles=handles,
                                         config=drive_cfg, max_step=sim_cfg.simulator.max_step_size)
    command = builder.AddSystem(ConstantValueSource(AbstractValue.Make(MotorCommand(0, v, 0))))
    builder.Connect(command.get_output_port(), drive.GetInputPort("motor_command"))
    if person_x0 is not None:
        person = builder.AddSystem(WalkingPerson(scene_graph, person_x0, 1.0))
        builder.Connect(person.get_output_port(),
                        scene_graph.get_source_pose_port(person.source_id))
    log = CollisionLog()
    monitor = CollisionMonitor.AddToBuilder(builder, plant=plant, scene_graph=scene_graph,
                                            handles=handles, log=log,
                                            period=sim_cfg.collision_period)
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(sim_cfg.simulator, simulator)
    simulator.AdvanceTo(duration)
    counts = monitor.GetOutputPort("collision_counts").Eval(
        monitor.GetMyContextFromRoot(simulator.get_context()))
    return log, counts


def test_driving_into_a_box_is_one_robot_at_fault_collision():
    # Front face at x = 2.0; the robot drives through it (no contact dynamics) and out.
    log, counts = _run(0.5, [(2.5, 0.0)])
    assert len(log.events) == 1
    event = log.events[0]
    assert event.other == "box_0" and event.kind == "static" and event.robot_at_fault
    assert event.robot_speed == pytest.approx(0.5, abs=0.01)
    # Onset when the front (x + 0.3) reaches 2.0, within one 20 Hz sample.
    assert event.time > 1.7 / 0.5 and event.time < 1.7 / 0.5 + 0.5
    assert counts == pytest.approx([1, 0])


def test_driving_parallel_to_a_box_records_none():
    log, counts = _run(0.5, [(2.5, 1.0), (2.5, -1.0)])
    assert log.events == []
    assert counts == pytest.approx([0, 0])


def test_person_walking_into_a_stopped_robot_is_not_robot_at_fault():
    log, counts = _run(0.0, [], person_x0=3.0, duration=5.0)
    assert len(log.events) == 1
    event = log.events[0]
    assert event.other == "person_0" and event.kind == "person"
    assert not event.robot_at_fault and event.robot_speed < 1e-6
    # Touch when the person's edge (x0 - t - 0.25) meets the robot front (0.3).
    assert math.isclose(event.time, 3.0 - 0.55, abs_tol=0.06)
    assert counts == pytest.approx([0, 1])
