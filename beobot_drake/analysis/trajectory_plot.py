"""The driven trajectory on the campus map (the route maps of §4, Fig. 15)."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PatchCollection  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402


def _box_corners(b: np.ndarray) -> np.ndarray:
    cx, cy, yaw, hx, hy = b[:5]
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    return local @ np.array([[c, s], [-s, c]]) + [cx, cy]


def plot_trajectory(path: str | Path, *, roads: list[tuple[np.ndarray, float]],
                    boxes: np.ndarray, circles: np.ndarray, route: np.ndarray,
                    log: np.ndarray, collisions_xy: np.ndarray, title: str) -> Path:
    """Write a PNG: roads, footprints, the route, the path coloured by speed.

    ``log`` rows are [t, x, y, yaw, v, omega]; ``boxes`` rows start with
    (cx, cy, yaw, hx, hy); ``circles`` rows with (cx, cy, r).
    """
    lo = route.min(axis=0) - 25
    hi = route.max(axis=0) + 25
    aspect = (hi[1] - lo[1]) / (hi[0] - lo[0])
    fig, ax = plt.subplots(figsize=(10, float(np.clip(10 * aspect, 4, 12)) + 0.8), dpi=110)
    for pts, _ in roads:
        # Widths are set in metres by _scale_road_widths once the view is known.
        ax.plot(pts[:, 0], pts[:, 1], color="0.82", lw=1.0, solid_capstyle="butt", zorder=1)
    ax.add_collection(PatchCollection([Polygon(_box_corners(b)) for b in boxes],
                                      facecolor="#8c6d5a", edgecolor="none", zorder=2))
    ax.add_collection(PatchCollection([Circle(c[:2], max(c[2], 0.15)) for c in circles],
                                      facecolor="#3d7a3d", edgecolor="none", zorder=2))
    ax.plot(route[:, 0], route[:, 1], "--", color="tab:blue", lw=1.0, label="route centre",
            zorder=3)
    if len(log) > 1:
        pts = log[:, 1:3]
        segs = np.stack([pts[:-1], pts[1:]], axis=1)
        lc = LineCollection(segs, cmap="viridis", linewidths=2.2, zorder=4)
        lc.set_array(np.abs(log[1:, 4]))
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, fraction=0.035, pad=0.02, label="speed [m/s]")
        ax.plot(*pts[0], "o", color="tab:green", ms=9, label="start", zorder=5)
        ax.plot(*pts[-1], "s", color="tab:red", ms=8, label="end", zorder=5)
    if len(collisions_xy):
        ax.plot(collisions_xy[:, 0], collisions_xy[:, 1], "x", color="red", ms=12, mew=3,
                label="collision", zorder=6)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=8)
    _scale_road_widths(ax, fig, roads)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out)
    plt.close(fig)
    return out


def _scale_road_widths(ax, fig, roads: list[tuple[np.ndarray, float]]) -> None:
    """Convert road line widths from metres to points for the current view."""
    fig.canvas.draw()
    x0, x1 = ax.get_xlim()
    bbox = ax.get_window_extent()
    points_per_m = bbox.width / (x1 - x0) * 72.0 / fig.dpi
    for line, (_, width) in zip(ax.lines[: len(roads)], roads, strict=True):
        line.set_linewidth(width * points_per_m)
