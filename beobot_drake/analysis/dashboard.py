"""One frame of the system dashboard (Fig. 16), drawn headless (Agg) from plain values.

Fig. 16 shows, around the robot's view: the road recognition output (VP as
a green disk, lateral position as a blue stub on the image bottom), the
salient landmark match, the segment estimation histogram, the global
topological map (robot location as a red square, goal as a blue star,
current segment in pink) and the local grid occupancy map with the planned
path. This module draws those panels, plus a close view of the MCL
particles around the estimate (on the global map they are one dot), from a
``DashboardSnapshot``; it holds values only (messages, arrays, strings), so
the same drawing serves the simulator recorder, logs and tests. The
histogram shows the classifier's likelihood and the particles' weight per
segment side by side. The camera overlay is
``analysis.road_overlay.draw_road_overlay``; the local map panel is the
Fig. 13 drawing of ``analysis.map_figure``. The ground truth is drawn
distinctly and labelled "truth (evaluation only)": the robot never sees it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from beobot_drake.analysis.map_figure import CYAN, plan_axes
from beobot_drake.analysis.road_overlay import draw_road_overlay
from beobot_drake.messages import GroundTruth, LocationEstimate, RoadEstimate, SegmentLikelihood
from beobot_drake.navigation.local_map import LocalMap
from beobot_drake.navigation.path_planner import PlanDebug
from beobot_drake.navigation.planner_config import RobotConfig
from beobot_drake.perception.road.road_config import HeadingConfig
from beobot_drake.perception.road.road_messages import RoadLines
from beobot_drake.world.topological_map import Route, TopologicalMap

PINK = (1.0, 0.41, 0.71)
PANEL_TITLES = ("Road recognition (§3.2.1)", "Landmark match (§3.1)",
                "Topological map and MCL (§3.1)", "MCL particles (§3.1)",
                "Segment estimation (Eq. 1)", "Local map and path (§3.2.2-3.2.3)")
MAP_MARGIN_M = 20.0
ZOOM_M = 12.0  # half width of the particle view (m)
METRE_TICK_STEP = 2.0


@dataclass(frozen=True, eq=False)
class TopoView:
    """The static map geometry under the particles: campus roads and the route's segments.

    ``roads`` are the road centre polylines (N, 2) of the whole campus and
    ``road_widths`` their widths (m), ``route`` the route polyline,
    ``segment_lines[k]`` the polyline of route segment k (id
    ``segment_ids[k]``), ``goal`` the route's end (x, y).
    """

    route_name: str
    roads: tuple[np.ndarray, ...]
    road_widths: tuple[float, ...]
    route: np.ndarray
    segment_ids: tuple[str, ...]
    segment_lines: tuple[np.ndarray, ...]
    goal: tuple[float, float]

    @staticmethod
    def of(topo: TopologicalMap, route: Route) -> TopoView:
        """The view of ``route`` on ``topo``."""
        lines = []
        for k in range(len(route.segments)):
            a, b = route.segment_s[k], route.segment_s[k + 1]
            inner = (route.cum_s > a) & (route.cum_s < b)
            s = np.concatenate([[a], route.cum_s[inner], [b]])
            lines.append(route.point_at(s)[0])
        end = route.points[-1]
        roads = topo.road_polylines()
        return TopoView(route_name=route.name, roads=tuple(p for p, _ in roads),
                        road_widths=tuple(float(w) for _, w in roads), route=route.points,
                        segment_ids=tuple(route.segments), segment_lines=tuple(lines),
                        goal=(float(end[0]), float(end[1])))


@dataclass(frozen=True, eq=False)
class LandmarkThumb:
    """The last landmark match (§3.1) over a small (160x120) image.

    ``box`` (x0, y0, x1, y1) is the matched landmark's salient region, in
    pixels of the frame it was recorded in (same size as ``image``), or None;
    ``age_s`` is how long ago the matched query frame was acquired.
    """

    image: np.ndarray
    box: tuple[int, int, int, int] | None
    landmark_id: int
    segment_id: str
    score: float
    age_s: float


@dataclass(frozen=True, eq=False)
class DashboardSnapshot:
    """Everything one dashboard frame shows; any part may be missing (None / empty).

    ``particles_xy`` (N, 2) and ``particle_w`` (N,) are the MCL particles on
    the map; ``particle_mass`` their total weight per route segment id.
    ``mm_per_px`` converts ``road.lateral`` to the stub's pixels (§3.2.1).
    ``truth`` is the simulator's ground truth, for evaluation only.
    """

    t: float
    topo: TopoView
    camera_rgb: np.ndarray | None = None
    road_lines: RoadLines | None = None
    road: RoadEstimate | None = None
    mm_per_px: float = HeadingConfig.mm_per_px
    local_map: LocalMap | None = None
    plan: PlanDebug | None = None
    robot_half_side: float = 0.5 * RobotConfig.length
    location: LocationEstimate | None = None
    particles_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    particle_w: np.ndarray = field(default_factory=lambda: np.zeros(0))
    particle_mass: tuple[tuple[str, float], ...] = ()
    segments: SegmentLikelihood | None = None
    landmark: LandmarkThumb | None = None
    truth: GroundTruth | None = None


def segment_mass(route: Route, s: np.ndarray, w: np.ndarray) -> tuple[tuple[str, float], ...]:
    """Total particle weight per route segment id (the MCL side of Fig. 16's histogram)."""
    k, _ = route.segment_at(np.asarray(s, dtype=float))
    mass = np.bincount(np.asarray(k), weights=np.asarray(w, dtype=float),
                       minlength=len(route.segments))
    return tuple((sid, float(m)) for sid, m in zip(route.segments, mass, strict=True))


def draw_dashboard(snapshot: DashboardSnapshot) -> Figure:
    """The Fig. 16-like frame: the ``PANEL_TITLES`` panels and a status line."""
    fig = Figure(figsize=(17.0, 8.6))
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 4, width_ratios=(1.0, 1.0, 0.7, 1.2), left=0.035, right=0.99,
                            bottom=0.09, top=0.86, wspace=0.25, hspace=0.45)
    _camera_panel(fig.add_subplot(grid[0, 0]), snapshot)
    _landmark_panel(fig.add_subplot(grid[1, 0]), snapshot)
    _topo_panel(fig.add_subplot(grid[0, 1]), snapshot)
    _zoom_panel(fig.add_subplot(grid[0, 2]), snapshot)
    _segment_panel(fig.add_subplot(grid[1, 1:3]), snapshot)
    _local_map_panel(fig.add_subplot(grid[:, 3]), snapshot)
    fig.suptitle(f"Beobot 2.0 dashboard (Fig. 16): route {snapshot.topo.route_name}, "
                 f"t = {snapshot.t:.2f} s\n{_status(snapshot)}", fontsize=11)
    return fig


def _status(snap: DashboardSnapshot) -> str:
    parts = []
    if snap.plan is not None:
        dwa = f", DWA {snap.plan.dwa_kind}" if snap.plan.dwa_kind else ""
        parts.append(f"plan: {snap.plan.mode}{dwa}, target {snap.plan.target_speed:.2f} m/s")
    loc = snap.location
    if loc is not None:
        parts.append(f"location: segment {loc.segment}, s = {loc.s:.1f} m, spread "
                     f"{loc.spread:.1f} m{'' if loc.valid else ' (not converged)'}")
        if snap.truth is not None:
            err = math.hypot(loc.x - snap.truth.x, loc.y - snap.truth.y)
            parts.append(f"error {err:.2f} m (evaluation only)")
    return " | ".join(parts) or "no brain output yet"


def _no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=9,
            color="0.4")


def _camera_panel(ax, snap: DashboardSnapshot) -> None:
    ax.set_title(PANEL_TITLES[0], fontsize=10)
    road = snap.road
    if road is not None:
        ax.set_title(f"{PANEL_TITLES[0]}\nheading {math.degrees(road.heading):.1f}°, lateral "
                     f"{road.lateral:+.2f} m{'' if road.valid else ' (not valid)'}",
                     fontsize=9)
    if snap.camera_rgb is None:
        _no_data(ax, "no camera frame")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    rgb = snap.camera_rgb
    if snap.road_lines is not None:
        # The stub marks the robot on the road: left of centre when it is left of the lock.
        lateral_m = road.lateral if road is not None else math.nan
        rgb = draw_road_overlay(rgb, snap.road_lines, -lateral_m * 1000.0 / snap.mm_per_px)
        ax.legend(handles=[
            Line2D([], [], color=(0.9, 0.16, 0.12), lw=2, label="road lines"),
            Line2D([], [], marker="o", ls="", color=(0.0, 0.86, 0.0), label="VP (heading)"),
            Line2D([], [], color=(0.12, 0.35, 1.0), lw=4, label="lateral position"),
            Line2D([], [], color="0.63", lw=1, label="horizon")],
            loc="upper right", fontsize=7, framealpha=0.8)
    else:
        ax.set_title(ax.get_title() + "\n(no road lines)", fontsize=9)
    ax.imshow(rgb, interpolation="nearest")
    ax.set_xlabel("u [px]", fontsize=8)
    ax.set_ylabel("v [px]", fontsize=8)
    ax.tick_params(labelsize=7)


def _landmark_panel(ax, snap: DashboardSnapshot) -> None:
    lm = snap.landmark
    if lm is None:
        ax.set_title(PANEL_TITLES[1], fontsize=10)
        _no_data(ax, "no landmark match yet")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    ax.set_title(f"{PANEL_TITLES[1]}\nlandmark #{lm.landmark_id} (segment {lm.segment_id}), "
                 f"score {lm.score:.2f}, {lm.age_s:.1f} s ago", fontsize=9)
    ax.imshow(lm.image, interpolation="nearest")
    if lm.box is not None:
        x0, y0, x1, y1 = lm.box
        ax.add_patch(Rectangle((x0 - 0.5, y0 - 0.5), x1 - x0 + 1, y1 - y0 + 1, fill=False,
                               ec="yellow", lw=2, label="landmark region (training frame)"))
        ax.legend(loc="upper right", fontsize=7, framealpha=0.8)
    ax.set_xlabel("u [px]", fontsize=8)
    ax.set_ylabel("v [px]", fontsize=8)
    ax.tick_params(labelsize=7)


def _map_layers(ax, snap: DashboardSnapshot, pt_per_m: float | None,
                marker_scale: float) -> None:
    """Roads, route, current segment (pink), particles, goal, estimate and truth.

    Roads are drawn ``pt_per_m`` points per metre of their width, or 3 pt when None.
    """
    topo = snap.topo
    for pts, width in zip(topo.roads, topo.road_widths, strict=True):
        ax.plot(pts[:, 0], pts[:, 1], "-", color="0.82", solid_capstyle="round", zorder=1,
                lw=3.0 if pt_per_m is None else width * pt_per_m)
    ax.plot(topo.route[:, 0], topo.route[:, 1], "--", color="tab:blue", lw=1,
            label=f"route {topo.route_name}", zorder=2)
    loc = snap.location
    if loc is not None and 0 <= loc.segment < len(topo.segment_lines):
        seg = topo.segment_lines[loc.segment]
        ax.plot(seg[:, 0], seg[:, 1], "-", color=PINK, lw=4, alpha=0.9,
                label=f"current segment {topo.segment_ids[loc.segment]}", zorder=3)
    if len(snap.particles_xy):
        w = np.asarray(snap.particle_w, dtype=float)
        size = marker_scale * (4.0 + 40.0 * w / max(float(w.max()), 1e-12))
        ax.scatter(snap.particles_xy[:, 0], snap.particles_xy[:, 1], s=size, c="darkorange",
                   alpha=0.6, lw=0, label=f"particles ({len(w)})", zorder=4)
    ax.plot(*topo.goal, "*", color="blue", ms=14, label="goal", zorder=5)
    if loc is not None:
        ax.plot(loc.x, loc.y, "s", color="red", ms=9, mec="darkred",
                label="estimate" + ("" if loc.valid else " (not converged)"), zorder=6)
    if snap.truth is not None:
        ax.plot(snap.truth.x, snap.truth.y, "o", mfc="none", mec="black", mew=2, ms=12,
                label="truth (evaluation only)", zorder=7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]", fontsize=8)
    ax.set_ylabel("y [m]", fontsize=8)
    ax.tick_params(labelsize=7)


def _topo_panel(ax, snap: DashboardSnapshot) -> None:
    ax.set_title(PANEL_TITLES[2], fontsize=10)
    _map_layers(ax, snap, pt_per_m=None, marker_scale=1.0)
    lo = snap.topo.route.min(axis=0) - MAP_MARGIN_M
    hi = snap.topo.route.max(axis=0) + MAP_MARGIN_M
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.legend(loc="best", fontsize=7, framealpha=0.8)


def _zoom_panel(ax, snap: DashboardSnapshot) -> None:
    """The map around the estimate (or the truth), where the particles are visible."""
    ax.set_title(f"{PANEL_TITLES[3]}\n±{ZOOM_M:.0f} m around the estimate", fontsize=9)
    centre = None
    if snap.location is not None:
        centre = (snap.location.x, snap.location.y)
    elif snap.truth is not None:
        centre = (snap.truth.x, snap.truth.y)
    if centre is None:
        _no_data(ax, "no location estimate yet")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    # Roads at their real width: points per metre of this square panel's box.
    box = ax.get_position()
    pt_per_m = min(box.width * ax.figure.get_figwidth(),
                   box.height * ax.figure.get_figheight()) * 72.0 / (2.0 * ZOOM_M)
    _map_layers(ax, snap, pt_per_m=pt_per_m, marker_scale=2.0)
    ax.set_xlim(centre[0] - ZOOM_M, centre[0] + ZOOM_M)
    ax.set_ylim(centre[1] - ZOOM_M, centre[1] + ZOOM_M)


def _segment_panel(ax, snap: DashboardSnapshot) -> None:
    ax.set_title(PANEL_TITLES[4], fontsize=10)
    like = {}
    if snap.segments is not None:
        like = dict(zip(snap.segments.segment_ids, np.asarray(snap.segments.probs, float),
                        strict=True))
    mass = dict(snap.particle_mass)
    ids = list(like) + [sid for sid in mass if sid not in like]
    if not ids:
        _no_data(ax, "no segment likelihood or particles")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    x = np.arange(len(ids))
    width = 0.4 if like and mass else 0.8
    current = None
    if snap.location is not None and 0 <= snap.location.segment < len(snap.topo.segment_ids):
        current = snap.topo.segment_ids[snap.location.segment]
    if current in ids:
        i = ids.index(current)
        ax.axvspan(i - 0.5, i + 0.5, color=PINK, alpha=0.35, lw=0, label="current segment")
    if like:
        ax.bar(x - (width / 2 if mass else 0.0), [like.get(s, 0.0) for s in ids], width,
               color="tab:blue", label="classifier likelihood")
    if mass:
        ax.bar(x + (width / 2 if like else 0.0), [mass.get(s, 0.0) for s in ids], width,
               color="darkorange", label="particle weight")
    ax.set_xticks(x, ids, rotation=60 if len(ids) > 8 else 0, fontsize=7)
    ax.set_xlim(-0.5, len(ids) - 0.5)
    ax.set_ylim(0.0, 1.05)
    ax.set_xlabel("segment", fontsize=8)
    ax.set_ylabel("probability", fontsize=8)
    ax.tick_params(axis="y", labelsize=7)
    ax.legend(loc="upper right", fontsize=7, framealpha=0.8)


def _local_map_panel(ax, snap: DashboardSnapshot) -> None:
    m = snap.local_map
    if m is None:
        ax.set_title(PANEL_TITLES[5], fontsize=10)
        _no_data(ax, "no local map yet")
        ax.set_xticks([])
        ax.set_yticks([])
        return
    plan_axes(ax, m, snap.plan, snap.robot_half_side)
    ax.set_title(f"{PANEL_TITLES[5]}\nmap up = heading {math.degrees(m.frame_heading):.0f}°, "
                 f"{m.cell * 100:.0f} cm cells", fontsize=9)
    metre_ticks(ax, m, METRE_TICK_STEP)
    handles, _ = ax.get_legend_handles_labels()
    handles += [Patch(fc="black", label="occupied"), Patch(fc=CYAN, ec="0.5", label="unknown"),
                Line2D([], [], marker="s", ls="", mfc="none", mec="red", ms=8, label="robot"),
                Line2D([], [], marker="*", ls="", color="magenta", ms=9, label="goal cell")]
    ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.85)


def metre_ticks(ax, m: LocalMap, step: float) -> None:
    """Label a map's pixel axes every ``step`` m of the map metric frame (f up, l left)."""
    rows, cols = m.occupancy.shape
    f_max = m.robot_row * m.cell - m.offset[0]
    f_min = (m.robot_row - rows + 1) * m.cell - m.offset[0]
    l_max = m.robot_col * m.cell - m.offset[1]
    l_min = (m.robot_col - cols + 1) * m.cell - m.offset[1]
    f_ticks = np.arange(math.ceil(f_min / step), math.floor(f_max / step) + 1) * step
    l_ticks = np.arange(math.ceil(l_min / step), math.floor(l_max / step) + 1) * step
    # set_ticks widens the view to every tick: keep the caller's (e.g. a zoom's) limits.
    xlim, ylim = ax.get_xlim(), ax.get_ylim()
    ax.set_yticks(m.robot_row - (f_ticks + m.offset[0]) / m.cell, [f"{v:g}" for v in f_ticks])
    ax.set_xticks(m.robot_col - (l_ticks + m.offset[1]) / m.cell, [f"{v:g}" for v in l_ticks])
    ax.set_xlim(xlim)
    ax.set_ylim(ylim)
    ax.set_ylabel("forward f [m]", fontsize=8)
    ax.set_xlabel("left l [m]", fontsize=8)
    ax.tick_params(labelsize=7)
