"""Navigation visuals around a closed loop: dashboard frames and the live Meshcat view.

Adds to a closed-loop builder, beside the station and the brain and with no
path back into either, a ``DashboardRecorder`` (Fig. 16 dashboards and
Fig. 13 local-map frames written inside a time window) and/or a
``MeshcatNav`` (local map, A*/smoothed/DWA paths and MCL particles in
Meshcat). Their inputs are connected by port name to the brain's exported
outputs (``location``, ``road_estimate``, ``local_map``, and, where the brain
exports them, ``road_lines``, ``segment_likelihood``, ``landmark_match``)
and to the sim station's ``camera_image`` and ``ground_truth``; ports with
no producer stay unconnected. The planner's ``plan_debug`` and MCL's
``particles`` come the same way, from the brain's exported memory outputs.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydrake.geometry import Meshcat
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from beobot_drake.diagrams.brain import Brain
from beobot_drake.perception.landmark_database import LandmarkDatabase
from beobot_drake.perception.road.road_config import HeadingConfig
from beobot_drake.systems.dashboard_recorder import DashboardRecorder
from beobot_drake.systems.meshcat_nav import MeshcatNav
from beobot_drake.world.topological_map import Route, TopologicalMap

DASHBOARD_PERIOD_S = 0.5  # 2 Hz: a frame takes about half a second to draw
MESHCAT_PERIOD_S = 0.25  # 4 Hz


@dataclass
class NavigationVisuals:
    recorder: DashboardRecorder | None
    meshcat_nav: MeshcatNav | None


def AddNavigationVisuals(builder: DiagramBuilder, brain: Brain, station: Diagram, *,
                         topo: TopologicalMap, route: Route,
                         out_dir: str | Path | None = None,
                         window: tuple[float, float] | None = None,
                         meshcat: Meshcat | None = None,
                         landmarks: LandmarkDatabase | None = None,
                         mm_per_px: float = HeadingConfig.mm_per_px,
                         dashboard_period: float = DASHBOARD_PERIOD_S,
                         meshcat_period: float = MESHCAT_PERIOD_S) -> NavigationVisuals:
    """Add the recorder (when ``out_dir`` and ``window`` are given) and the Meshcat view.

    ``brain`` is the brain already added to ``builder`` (``brain.diagram``),
    ``station`` the sim (or hardware) station system in it; ``landmarks`` the
    landmark database, for the match thumbnail's region box.
    """
    if (out_dir is None) != (window is None):
        raise ValueError("AddNavigationVisuals: out_dir and window go together, got "
                         f"out_dir={out_dir!r}, window={window!r}")
    producers = (brain.diagram, station)
    recorder = nav = None
    if out_dir is not None:
        recorder = builder.AddSystem(DashboardRecorder(
            out_dir=out_dir, window=window, topo=topo, route=route, period=dashboard_period,
            landmarks=landmarks, mm_per_px=mm_per_px))
        _connect_by_name(builder, producers, recorder)
    if meshcat is not None:
        nav = builder.AddSystem(MeshcatNav(meshcat=meshcat, route=route, period=meshcat_period))
        _connect_by_name(builder, producers, nav)
    return NavigationVisuals(recorder, nav)


def _connect_by_name(builder: DiagramBuilder, producers: tuple[Diagram, ...],
                     consumer: LeafSystem) -> None:
    """Each input of ``consumer`` from the first producer with an output of that name."""
    for i in range(consumer.num_input_ports()):
        port = consumer.get_input_port(i)
        for producer in producers:
            if producer.HasOutputPort(port.get_name()):
                builder.Connect(producer.GetOutputPort(port.get_name()), port)
                break
