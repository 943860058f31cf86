"""Collision counting LeafSystem (DESIGN.md "Plant and sensors": collisions, §4)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import GeometryId, QueryObject, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder, LeafSystem, State

from beobot_drake.systems.beobot_handles import BeobotHandles
from beobot_drake.world.collision_log import CollisionLog, Contact


class CollisionMonitor(LeafSystem):
    """Counts onsets of overlap between the robot footprint and any other geometry.

    .. pydrake_system::

        name: CollisionMonitor
        input_ports:
        - geometry_query
        - state
        output_ports:
        - collision_counts

    ``geometry_query``: SceneGraph's QueryObject; ``state``: the robot's
    PlanarJoint state [x, y, yaw, vx, vy, wz]. Every ``period`` seconds
    (SimConfig.collision_period, 20 Hz) it runs ComputePointPairPenetration
    and keeps the pairs that hold one of ``robot_geometries``. State: the set
    of GeometryId values in contact (abstract, small) and the counts.
    ``collision_counts`` = [robot at fault, not at fault]. Each onset is
    appended to ``log`` (a side log, never read back) with the other
    geometry's SceneGraph name; ``person_<i>`` / ``vehicle_<i>`` names mark
    crowd members, anything else is static.
    """

    def __init__(
        self, *, robot_geometries: Iterable[GeometryId], log: CollisionLog, period: float = 0.05
    ):
        super().__init__()
        if not period > 0:
            raise ValueError(f"sim.collision_period = {period!r}: must be > 0")
        self._robot = frozenset(robot_geometries)
        if not self._robot:
            raise ValueError("CollisionMonitor: robot_geometries is empty (no collision geometry)")
        self._log = log
        self._query_port = self.DeclareAbstractInputPort(
            "geometry_query", AbstractValue.Make(QueryObject()))
        self._state_port = self.DeclareVectorInputPort("state", 6)
        self._contacts = self.DeclareAbstractState(AbstractValue.Make(frozenset()))
        self._counts = self.DeclareDiscreteState(2)
        self.DeclareStateOutputPort("collision_counts", self._counts)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._update)

    @staticmethod
    def AddToBuilder(
        builder: DiagramBuilder,
        *,
        plant: MultibodyPlant,
        scene_graph: SceneGraph,
        handles: BeobotHandles,
        log: CollisionLog,
        period: float = 0.05,
        name: str = "collision_monitor",
    ) -> CollisionMonitor:
        """Add a monitor of the robot footprint (``handles.footprint``); plant finalized.

        Refuses a plant that owns collision geometry: a continuous plant would
        then add penalty contact forces and throw on crowd contacts (see
        diagrams/robot.py).
        """
        if plant.num_collision_geometries() > 0:
            raise ValueError(
                f"CollisionMonitor: plant owns {plant.num_collision_geometries()} collision "
                "geometries; register proximity geometry with SceneGraph directly so the "
                "plant computes no contact forces")
        monitor = builder.AddNamedSystem(name, CollisionMonitor(
            robot_geometries=[handles.footprint], log=log, period=period))
        builder.Connect(scene_graph.get_query_output_port(), monitor.GetInputPort("geometry_query"))
        builder.Connect(plant.get_state_output_port(handles.model_instance),
                        monitor.GetInputPort("state"))
        return monitor

    def _robot_contacts(self, query: QueryObject) -> list[Contact]:
        inspector = query.inspector()
        out = []
        for pair in query.ComputePointPairPenetration():
            if pair.id_A in self._robot and pair.id_B not in self._robot:
                other, toward = pair.id_B, -pair.nhat_BA_W
            elif pair.id_B in self._robot and pair.id_A not in self._robot:
                other, toward = pair.id_A, pair.nhat_BA_W
            else:
                continue
            point = 0.5 * (pair.p_WCa + pair.p_WCb)
            out.append(Contact(key=other.get_value(), name=inspector.GetName(other),
                               point=(float(point[0]), float(point[1])),
                               normal=(float(toward[0]), float(toward[1]))))
        return out

    def _update(self, context: Context, state: State) -> None:
        x, y, yaw, vx, vy, wz = self._state_port.Eval(context).tolist()
        contacts = self._robot_contacts(self._query_port.Eval(context))
        previous = context.get_abstract_state(self._contacts).get_value()
        current, new = self._log.observe(
            context.get_time(), previous, contacts, (x, y, yaw), (vx, vy, wz))
        state.get_mutable_abstract_state(self._contacts).set_value(current)
        if new:
            counts = context.get_discrete_state(self._counts).get_value().copy()
            counts += np.array([sum(e.robot_at_fault for e in new),
                                sum(not e.robot_at_fault for e in new)])
            state.get_mutable_discrete_state(self._counts).set_value(counts)
