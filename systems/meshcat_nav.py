"""Live Meshcat view of the navigation state (Figs. 11, 13 and 16 in the 3-D scene).

Every ``period`` seconds of sim time (4 Hz by default) it publishes, under
``/<prefix>`` of the given Meshcat:

- ``local``: the local map frame (§3.2.2), placed at the robot and turned
  to the map's up axis ``frame_heading``; in it ``local/map`` the grid as a
  point cloud coloured as Fig. 11's D (white free, black occupied, cyan
  unknown), and ``local/astar`` (green), ``local/smoothed`` (blue) and
  ``local/dwa`` (orange) lines from the planner's last ``PlanDebug`` (§3.2.3);
- ``particles``: the MCL particles on the route (orange point cloud) and
  ``estimate``: the location estimate (red sphere), in the world frame (§3.1).

The local frame is placed at the ground-truth position when that input is
connected (so the map can be compared with the rendered scene), else at the
location estimate. The map's heading is the brain's own ``frame_heading``,
so a compass error shows as a rotated map. ``plan_debug`` and ``particles``
are the planner's and MCL's memory outputs.
Meshcat recordings animate transforms only (given the sim time here): a
replay shows the local frame and the estimate move, but the lines and
clouds of the last frame.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import Value
from pydrake.geometry import Meshcat, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.perception import BaseField, Fields, PointCloud
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from beobot_drake.analysis.map_figure import d_image
from beobot_drake.navigation.local_map import LocalMap
from beobot_drake.navigation.path_planner import PlanDebug
from beobot_drake.systems.port_values import read_input
from beobot_drake.world.topological_map import Route

MAP_Z = 0.02  # just above the ground, under the paths
PATH_Z = {"astar": 0.06, "smoothed": 0.08, "dwa": 0.10}
PATH_RGBA = {"astar": Rgba(0.2, 0.8, 0.2, 1.0), "smoothed": Rgba(0.0, 0.0, 1.0, 1.0),
             "dwa": Rgba(1.0, 0.55, 0.0, 1.0)}
PARTICLE_Z = 0.15
PARTICLE_SIZE = 0.3
ESTIMATE_Z = 0.5
ESTIMATE_RADIUS = 0.3


def _cloud(xyz: np.ndarray, rgb: np.ndarray | None = None) -> PointCloud:
    fields = BaseField.kXYZs | (BaseField.kRGBs if rgb is not None else BaseField.kNone)
    cloud = PointCloud(xyz.shape[1], Fields(fields))
    cloud.mutable_xyzs()[:] = xyz
    if rgb is not None:
        cloud.mutable_rgbs()[:] = rgb
    return cloud


class MeshcatNav(LeafSystem):
    """Publishes the local map, the planner's paths and the MCL particles (see module doc).

    .. pydrake_system::

        name: MeshcatNav
        input_ports:
        - local_map
        - location
        - ground_truth
        - plan_debug
        - particles
        output_ports: []
    """

    def __init__(self, *, meshcat: Meshcat, route: Route, period: float = 0.25,
                 prefix: str = "nav") -> None:
        super().__init__()
        if not period > 0.0:
            raise ValueError(f"MeshcatNav: period must be > 0 s, got {period!r}")
        self.set_name("meshcat_nav")
        self._meshcat, self._route = meshcat, route
        self.prefix = "/" + prefix.strip("/")
        self._ports = {name: self.DeclareAbstractInputPort(name, Value[object](None))
                       for name in ("local_map", "location", "ground_truth", "plan_debug",
                                    "particles")}
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)

    def _publish(self, context: Context) -> EventStatus:
        v = {name: read_input(port, context) for name, port in self._ports.items()}
        location, truth, local_map = v["location"], v["ground_truth"], v["local_map"]
        anchor = truth if truth is not None else location
        if local_map is not None and anchor is not None:
            self._local(local_map, v["plan_debug"], anchor.x, anchor.y, context.get_time())
        particles = v["particles"]
        if particles is not None:
            xy = self._route.point_at(particles.s)[0]
            xyz = np.vstack([xy.T, np.full(len(xy), PARTICLE_Z)])
            self._meshcat.SetObject(f"{self.prefix}/particles", _cloud(xyz), PARTICLE_SIZE,
                                    Rgba(1.0, 0.55, 0.0, 1.0))
        if location is not None:
            path = f"{self.prefix}/estimate"
            self._meshcat.SetObject(path, Sphere(ESTIMATE_RADIUS), Rgba(1.0, 0.0, 0.0, 0.8))
            self._meshcat.SetTransform(path, RigidTransform([location.x, location.y,
                                                             ESTIMATE_Z]), context.get_time())
        return EventStatus.Succeeded()

    def _local(self, m: LocalMap, plan: PlanDebug | None, x: float, y: float,
               t: float) -> None:
        """The map cloud and the paths in the local frame at (x, y), up axis frame_heading."""
        base = f"{self.prefix}/local"
        self._meshcat.SetTransform(base, RigidTransform(
            RotationMatrix.MakeZRotation(m.frame_heading), [x, y, 0.0]), t)
        rows, cols = np.indices(m.occupancy.shape)
        fl = m.cell_center(rows.ravel(), cols.ravel())
        xyz = np.vstack([fl.T, np.full(len(fl), MAP_Z)])
        rgb = (d_image(m.occupancy).reshape(-1, 3).T * 255).astype(np.uint8)
        self._meshcat.SetObject(f"{base}/map", _cloud(xyz, rgb), m.cell)
        paths = {"astar": np.zeros((0, 2)), "smoothed": np.zeros((0, 2)), "dwa": np.zeros((0, 2))}
        if plan is not None:
            if len(plan.astar_path):
                paths["astar"] = m.cell_center(plan.astar_path[:, 0], plan.astar_path[:, 1])
            paths["smoothed"] = np.asarray(plan.smoothed).reshape(-1, 2)
            paths["dwa"] = np.asarray(plan.arc)[:, :2].reshape(-1, 2)
        for name, fl in paths.items():
            path = f"{base}/{name}"
            if len(fl) < 2:
                self._meshcat.Delete(path)
                continue
            xyz = np.vstack([fl.T, np.full(len(fl), PATH_Z[name])])
            self._meshcat.SetLine(path, np.asfortranarray(xyz), 3.0, PATH_RGBA[name])
