"""Timeline charts in the style of the paper's Figs. 5, 10, 12 and 14.

One row per module (station sensors on top, the motor command at the bottom), a
block from trigger to release for each processing step, a downward marker where
the output is released (the paper's arrow dropping from the right end of a block,
§3.1), hollow circles for triggers dropped while busy, and acquisition ticks on
sensor rows. The row label carries the achieved throughput in parentheses, as in
the paper. Uses matplotlib's Agg canvas directly (no pyplot, no global backend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from beobot_drake.analysis.timing import module_order, rates
from beobot_drake.analysis.trace_io import Trace

# (file stem, subsystem or None for all modules, chart title, paper figure).
FIGURES = (
    ("timeline_fig05_localization", "localization", "Localization subsystem", "Fig. 5"),
    ("timeline_fig10_road", "road", "Road recognition", "Fig. 10"),
    ("timeline_fig12_navigation", "navigation", "Grid map construction and navigation",
     "Fig. 12"),
    ("timeline_fig14_all", None, "Full system", "Fig. 14"),
)
COLORS = {"station": "#4d4d4d", "localization": "#800000", "road": "#1f5fa8",
          "navigation": "#2a7f3f", "driver": "#b8860b"}
OTHER_COLOR = "#6a3d9a"
BLOCK_H = 0.6  # block height in row units (rows are 1 apart)
ARROW_H = 0.14
FIG_W_IN, DPI = 16.0, 110


def chart_modules(trace: Trace, subsystem: str | None) -> list[str]:
    """Rows of one chart: the subsystem's modules plus the modules feeding them.

    A feeder is a module of another subsystem whose output port name is one of the
    subsystem's input ports or lineage sources (e.g. the camera and odometry rows of
    Fig. 5, the road heading row of Fig. 12). ``None`` selects every module (Fig. 14).
    """
    order = module_order(trace)
    if subsystem is None:
        return order
    own = trace.subsystem == subsystem
    if not own.any():
        return []
    wanted: set[str] = set()
    for i in np.flatnonzero(own):
        wanted.update(trace.inputs[i], trace.sources[i])
    return [m for m in order
            if trace.module_info(m)[0] == subsystem or trace.module_info(m)[1] in wanted]


def _draw_row(ax, trace: Trace, module: str, y: float, t0: float, t1: float,
              px_per_s: float) -> None:
    """Blocks, release arrows, drops and acquisition ticks of one module in [t0, t1]."""
    subsystem = trace.module_info(module)[0]
    color = COLORS.get(subsystem, OTHER_COLOR)
    mine = trace.module == module
    trig, rel, status = trace.trigger_t[mine], trace.release_t[mine], trace.status[mine]
    # Pending blocks run to the end of the window; "none" blocks last their applied latency.
    end = np.select([status == "pending", status == "none"],
                    [np.full(trig.shape, t1), trig + np.nan_to_num(trace.latency_s[mine])], rel)
    in_window = (trig <= t1) & (end >= t0)  # NaN end (dropped) compares False
    lo, hi = y - BLOCK_H / 2, y + BLOCK_H / 2
    triggered_here = (trig >= t0) & (trig <= t1)
    if subsystem == "station":
        ax.vlines(trig[triggered_here], lo, hi, color=color, linewidth=0.6)
    for kind, alpha, hatch in (("released", 0.85, None), ("none", 0.35, None),
                               ("pending", 0.35, "////")):
        sel = in_window & (status == kind)
        if sel.any():
            # The edge gives even a sub-pixel block a visible 1 px width.
            ax.broken_barh(list(zip(trig[sel], end[sel] - trig[sel], strict=True)),
                           (lo, BLOCK_H), facecolors=color, edgecolors=color, alpha=alpha,
                           linewidth=0.6, hatch=hatch)
    out = rel[in_window & (status == "released") & (rel <= t1)]
    if out.size and (subsystem != "station" or np.any(trace.latency_s[mine] > 0)):
        # The output arrow drops from the block's right end; arrow heads only where they
        # do not merge into a band (a 30 Hz row over 10 s leaves ~5 px per output).
        ax.vlines(out, lo - ARROW_H, lo, color="black", linewidth=0.7)
        if out.size < 2 or np.median(np.diff(np.sort(out))) * px_per_s >= 10:
            ax.plot(out, np.full(out.size, lo - ARROW_H), linestyle="none", marker="v",
                    markersize=3.5, color="black")
    dropped = trig[triggered_here & (status == "dropped")]
    ax.plot(dropped, np.full(dropped.size, hi + 0.08), linestyle="none", marker="o",
            markersize=2.5, markerfacecolor="none", markeredgecolor=color, markeredgewidth=0.6)


def _legend_handles() -> list:
    return [
        Patch(color="#808080", alpha=0.85, label="processing (trigger to release)"),
        Line2D([], [], linestyle="none", marker="v", color="black", label="output released"),
        Line2D([], [], linestyle="none", marker="o", markersize=4, markerfacecolor="none",
               color="#808080", label="trigger dropped (busy)"),
        Line2D([0], [0], marker="|", linestyle="none", markersize=9, color="#4d4d4d",
               label="sensor acquisition"),
        Patch(facecolor="#c0c0c0", hatch="////", label="in flight at end of run"),
    ]


def draw_chart(trace: Trace, modules: list[str], t0: float, t1: float, title: str,
               path: Path) -> Path:
    """Write one timeline PNG of ``modules`` (top to bottom) over sim time [t0, t1]."""
    rate = rates(trace)
    n = len(modules)
    fig = Figure(figsize=(FIG_W_IN, 1.9 + 0.42 * n), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    labels = []
    for row, module in enumerate(modules):
        _draw_row(ax, trace, module, n - 1 - row, t0, t1, 0.85 * FIG_W_IN * DPI / (t1 - t0))
        hz = rate[module].output_hz
        labels.append(f"{module} ({hz:.3g} Hz)" if np.isfinite(hz) else f"{module} (- Hz)")
    ax.set_yticks(np.arange(n - 1, -1, -1), labels, fontsize=9)
    for tick, module in zip(ax.get_yticklabels(), modules, strict=True):
        tick.set_color(COLORS.get(trace.module_info(module)[0], OTHER_COLOR))
    ax.set_ylim(-0.6, n - 0.4)
    ax.set_xlim(t0, t1)
    ax.set_xlabel("sim time [s]")
    ax.set_ylabel("module (achieved output rate)")
    ax.grid(axis="x", linestyle=":", linewidth=0.6, color="#b0b0b0")
    for y in np.arange(n - 1) + 0.5:
        ax.axhline(y, color="#e0e0e0", linewidth=0.6)
    ax.set_title(f"{title}: t = {t0:.4g} to {t1:.4g} s", loc="left", fontsize=11)
    fig.legend(handles=_legend_handles(), loc="outside lower center", ncol=5, fontsize=8,
               frameon=False)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    return path


def draw_timelines(trace: Trace, t0: float, t1: float, out_dir: str | Path) -> list[Path]:
    """Write the Figs. 5/10/12/14-style PNGs for [t0, t1] into ``out_dir``.

    A subsystem with no rows in the trace gets no chart. Returns the written paths.
    """
    if not t1 > t0:
        raise ValueError(f"timeline window: t1 ({t1!r}) must be after t0 ({t0!r})")
    written = []
    for stem, subsystem, name, figure in FIGURES:
        modules = chart_modules(trace, subsystem)
        if modules:
            title = f"{name} timeline (mirrors {figure} of Siagian et al., JFR 2014)"
            written.append(draw_chart(trace, modules, t0, t1, title,
                                      Path(out_dir) / f"{stem}.png"))
    return written
