"""Figures of the local map and the planner's stages (Figs. 11 and 13), headless (Agg).

Fig. 11: the discrete map D (white free, black occupied, cyan unknown), the
blurred map B and the biased map F side by side. Fig. 13: the local map with
the A* path (green), the elastic-band path (blue), the DWA arc (orange) and
the robot (red square footprint with a red disk at its centre), plus a zoom
around the robot. Uses matplotlib's Agg canvas directly (no pyplot, no global
backend). The map's up axis (row 0) is drawn up and its left (lower
column numbers) on the left, as the robot sees it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Polygon

from beobot_drake.navigation.local_map import OCCUPIED, UNKNOWN, LocalMap
from beobot_drake.navigation.path_planner import PlanDebug

CYAN = (0.0, 1.0, 1.0)
ZOOM_M = 1.8  # half width of the zoomed view (m)


def d_image(occupancy: np.ndarray) -> np.ndarray:
    """RGB of D: white free, black occupied, cyan unknown (Fig. 11 left)."""
    rgb = np.ones(occupancy.shape + (3,))
    rgb[occupancy >= OCCUPIED] = 0.0
    rgb[occupancy <= UNKNOWN] = CYAN
    return rgb


def cost_image(values: np.ndarray, occupancy: np.ndarray) -> np.ndarray:
    """RGB of a cost map (B or F): white 0 to black 1, unknown cells cyan."""
    rgb = np.repeat((1.0 - np.clip(values, 0.0, 1.0))[..., None], 3, axis=-1)
    rgb[occupancy <= UNKNOWN] = CYAN
    return rgb


def to_pixels(local_map: LocalMap, fl: np.ndarray) -> np.ndarray:
    """Map metric points (..., 2) -> image (x = column, y = row), fractional."""
    fl = np.asarray(fl, dtype=float)
    row = local_map.robot_row - (fl[..., 0] + local_map.offset[0]) / local_map.cell
    col = local_map.robot_col - (fl[..., 1] + local_map.offset[1]) / local_map.cell
    return np.stack([col, row], axis=-1)


def draw_layers(local_map: LocalMap, f_map: np.ndarray | None) -> Figure:
    """Fig. 11: D, B and F side by side (F omitted when None)."""
    panels = [("D (discrete)", d_image(local_map.occupancy)),
              ("B (blurred, Eq. 8)", cost_image(local_map.cost, local_map.occupancy))]
    if f_map is not None:
        panels.append(("F (biased, Eq. 9)", cost_image(f_map, local_map.occupancy)))
    fig = Figure(figsize=(3.2 * len(panels), 3.4))
    FigureCanvasAgg(fig)
    for i, (title, img) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), i + 1)
        ax.imshow(img, interpolation="nearest")
        ax.plot(local_map.robot_col, local_map.robot_row, "o", color="red", ms=4)
        ax.set_title(title, fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.tight_layout()
    return fig


def _footprint(local_map: LocalMap, half: float) -> np.ndarray:
    c, s = np.cos(local_map.robot_heading), np.sin(local_map.robot_heading)
    corners = np.array([[half, half], [half, -half], [-half, -half], [-half, half]])
    return to_pixels(local_map, corners @ np.array([[c, s], [-s, c]]))


def _draw_corridor(ax, local_map: LocalMap, corridor: tuple[float, float]) -> None:
    """The road corridor's two edges, lines along the map's up axis."""
    rows = local_map.occupancy.shape[0]
    f = np.array([(local_map.robot_row - rows) * local_map.cell,
                  local_map.robot_row * local_map.cell])
    centre, half = corridor
    for k, edge in enumerate((centre - half, centre + half)):
        p = to_pixels(local_map, np.c_[f, np.full(2, edge)])
        ax.plot(p[:, 0], p[:, 1], "--", color="purple", lw=1,
                label="road corridor" if k == 0 else None)


def plan_axes(ax, local_map: LocalMap, debug: PlanDebug | None, half: float) -> None:
    ax.imshow(d_image(local_map.occupancy), interpolation="nearest")
    obs = to_pixels(local_map, np.asarray(local_map.obstacles).reshape(-1, 2))
    ax.plot(obs[:, 0], obs[:, 1], ".", color="0.45", ms=1.5)
    if debug is not None:
        if len(debug.astar_path):
            ax.plot(debug.astar_path[:, 1], debug.astar_path[:, 0], "-", color="limegreen",
                    lw=2, label="A*")
        if len(debug.smoothed):
            p = to_pixels(local_map, debug.smoothed)
            ax.plot(p[:, 0], p[:, 1], "-", color="blue", lw=1.5, label="elastic band")
        if len(debug.arc):
            p = to_pixels(local_map, debug.arc[:, :2])
            ax.plot(p[:, 0], p[:, 1], "-", color="orange", lw=2, label="DWA")
        if debug.goal_cell is not None:
            ax.plot(debug.goal_cell[1], debug.goal_cell[0], "*", color="magenta", ms=9)
        if debug.corridor is not None:
            _draw_corridor(ax, local_map, debug.corridor)
    ax.add_patch(Polygon(_footprint(local_map, half), closed=True, fill=False, ec="red", lw=1.5))
    centre = to_pixels(local_map, np.zeros(2))
    ax.add_patch(Circle(tuple(centre), 0.6 * half / local_map.cell, color="red"))
    rows, cols = local_map.occupancy.shape
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_xticks([])
    ax.set_yticks([])


def draw_local_map(local_map: LocalMap, debug: PlanDebug | None,
                   path: str | Path | None = None, half_side: float = 0.3) -> Figure:
    """Fig. 13: the whole local map and a zoom around the robot; saved to ``path`` if given."""
    fig = Figure(figsize=(8.0, 4.2))
    FigureCanvasAgg(fig)
    full = fig.add_subplot(1, 2, 1)
    plan_axes(full, local_map, debug, half_side)
    mode = "" if debug is None else f" - {debug.mode}"
    full.set_title(f"t = {local_map.stamp:.2f} s{mode}", fontsize=9)
    zoom = fig.add_subplot(1, 2, 2)
    plan_axes(zoom, local_map, debug, half_side)
    cx, cy = to_pixels(local_map, np.zeros(2))
    r = ZOOM_M / local_map.cell
    zoom.set_xlim(cx - r, cx + r)
    zoom.set_ylim(cy + r, cy - r)
    full.add_patch(Polygon([(cx - r, cy - r), (cx + r, cy - r), (cx + r, cy + r),
                            (cx - r, cy + r)], closed=True, fill=False, ec="red", lw=1))
    if debug is not None and len(debug.astar_path):
        zoom.legend(loc="lower right", fontsize=7)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=100)
    return fig


def save_frames(frames: list[tuple[float, LocalMap, PlanDebug | None]],
                out_dir: str | Path) -> list[Path]:
    """One Fig. 13 PNG per (t, local map, debug) frame in ``out_dir``; returns the files."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for i, (t, local_map, debug) in enumerate(frames):
        file = out / f"plan_{i:05d}_{t:08.3f}s.png"
        draw_local_map(local_map, debug, file)
        files.append(file)
    return files
