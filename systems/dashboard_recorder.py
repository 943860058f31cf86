"""Dashboard frame recorder (Fig. 16; Figs. 11/13 local map frames), evaluation only.

Every ``period`` seconds of sim time inside ``window`` = [t0, t1] it reads
the latest value of each input (any input may be unconnected or still
empty; ``plan_debug`` is the path planner's last ``PlanDebug`` and
``particles`` the MCL particle set), builds an
``analysis.dashboard.DashboardSnapshot`` and
writes ``dashboard_<t>.png`` (Fig. 16) and ``local_map_<t>.png`` (Fig. 13,
``analysis.map_figure.draw_local_map``) into ``out_dir``. It has no
outputs, so it never feeds back into the loop.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from pydrake.common.value import Value
from pydrake.systems.framework import Context, EventStatus, LeafSystem

from beobot_drake.analysis.dashboard import (
    DashboardSnapshot,
    LandmarkThumb,
    TopoView,
    draw_dashboard,
    metre_ticks,
    segment_mass,
)
from beobot_drake.analysis.map_figure import draw_local_map
from beobot_drake.messages import Image, LandmarkMatch
from beobot_drake.navigation.planner_config import RobotConfig
from beobot_drake.perception.feature_maps import small_image
from beobot_drake.perception.features_config import FeaturesConfig
from beobot_drake.perception.landmark_database import LandmarkDatabase
from beobot_drake.perception.road.road_config import HeadingConfig
from beobot_drake.systems.port_values import read_input
from beobot_drake.world.topological_map import Route, TopologicalMap

INPUTS = ("camera_image", "road_lines", "road_estimate", "local_map", "location",
          "segment_likelihood", "landmark_match", "ground_truth", "plan_debug", "particles")
DASHBOARD_DPI = 90
LOCAL_MAP_DPI = 100
LOCAL_MAP_TICKS_M = (2.0, 0.5)  # metre tick step of Fig. 13's whole map and its zoom


class DashboardRecorder(LeafSystem):
    """Writes dashboard and local-map PNGs at ``period`` inside ``window`` (see module doc).

    .. pydrake_system::

        name: DashboardRecorder
        input_ports:
        - camera_image
        - road_lines
        - road_estimate
        - local_map
        - location
        - segment_likelihood
        - landmark_match
        - ground_truth
        - plan_debug
        - particles
        output_ports: []
    """

    def __init__(self, *, out_dir: str | Path, window: tuple[float, float], topo: TopologicalMap,
                 route: Route, period: float = 0.5,
                 landmarks: LandmarkDatabase | None = None,
                 features: FeaturesConfig | None = None,
                 mm_per_px: float = HeadingConfig.mm_per_px,
                 robot_half_side: float = 0.5 * RobotConfig.length) -> None:
        super().__init__()
        t0, t1 = window
        if not (math.isfinite(t0) and t0 >= 0.0 and t1 >= t0):
            raise ValueError(f"DashboardRecorder: window must be 0 <= t0 <= t1, got {window!r}")
        if not period > 0.0:
            raise ValueError(f"DashboardRecorder: period must be > 0 s, got {period!r}")
        self.set_name("dashboard_recorder")
        self._out = Path(out_dir)
        self._t1 = float(t1)
        self._route = route
        self._view = TopoView.of(topo, route)
        self._landmarks = landmarks
        self._features = features or FeaturesConfig()
        self._mm_per_px, self._half = mm_per_px, robot_half_side
        self._ports = {name: self.DeclareAbstractInputPort(name, Value[object](None))
                       for name in INPUTS}
        self.written: list[Path] = []
        self.DeclarePeriodicPublishEvent(period, float(t0), self._publish)

    def _publish(self, context: Context) -> EventStatus:
        t = context.get_time()
        if t > self._t1 + 1e-9:
            return EventStatus.DidNothing()
        snapshot = self.snapshot(context)
        self._out.mkdir(parents=True, exist_ok=True)
        dash = self._out / f"dashboard_{t:08.3f}.png"
        draw_dashboard(snapshot).savefig(dash, dpi=DASHBOARD_DPI)
        self.written.append(dash)
        if snapshot.local_map is not None:
            plan = self._out / f"local_map_{t:08.3f}.png"
            fig = draw_local_map(snapshot.local_map, snapshot.plan, None, self._half)
            for ax, step in zip(fig.axes, LOCAL_MAP_TICKS_M, strict=True):
                metre_ticks(ax, snapshot.local_map, step)
            fig.suptitle("Local map D with the A* (green), elastic band (blue) and DWA "
                         "(orange) paths (Fig. 13)", fontsize=10)
            fig.tight_layout()
            fig.savefig(plan, dpi=LOCAL_MAP_DPI)
            self.written.append(plan)
        return EventStatus.Succeeded()

    def snapshot(self, context: Context) -> DashboardSnapshot:
        """The dashboard values at the context's time."""
        t = context.get_time()
        v = {name: read_input(port, context) for name, port in self._ports.items()}
        image: Image | None = v["camera_image"]
        plan, particles = v["plan_debug"], v["particles"]
        xy, w, mass = np.zeros((0, 2)), np.zeros(0), ()
        if particles is not None:
            xy = self._route.point_at(particles.s)[0]
            w = np.asarray(particles.w)
            mass = segment_mass(self._route, particles.s, particles.w)
        return DashboardSnapshot(
            t=t, topo=self._view, camera_rgb=None if image is None else image.rgb,
            road_lines=v["road_lines"], road=v["road_estimate"], mm_per_px=self._mm_per_px,
            local_map=v["local_map"], plan=plan, robot_half_side=self._half,
            location=v["location"], particles_xy=xy, particle_w=w, particle_mass=mass,
            segments=v["segment_likelihood"],
            landmark=self._thumb(t, v["landmark_match"], image), truth=v["ground_truth"])

    def _thumb(self, t: float, match: LandmarkMatch | None,
               image: Image | None) -> LandmarkThumb | None:
        """The match over the current small image, boxed where the landmark was recorded.

        ``LandmarkMatch`` does not carry the query region, so the box is the
        matched landmark's region in its training frame (``LandmarkDatabase.boxes``);
        the match passed the view-offset check, so it is near the same place.
        """
        if match is None or image is None:
            return None
        box = None
        if self._landmarks is not None:
            rows = np.flatnonzero(self._landmarks.ids == match.landmark_id)
            if len(rows):
                box = tuple(int(b) for b in self._landmarks.boxes[rows[0]])
        return LandmarkThumb(image=small_image(image.rgb, self._features), box=box,
                             landmark_id=match.landmark_id, segment_id=match.segment_id,
                             score=match.score, age_s=t - match.stamp)
