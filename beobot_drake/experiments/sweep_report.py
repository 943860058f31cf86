"""``OUT/sweep.md`` of ``beobot sweep``: each metric against the swept values (Use 2).

For every grid point: the median over seeds and 95% bootstrap CI of the
closed-loop metrics (localization error, lateral deviation, speed, distance,
collisions, finished) and of the end-to-end timing chains of each run's
trace (camera -> motor command, LRF -> motor command, camera -> location;
their median and p95 per run, cf. the timelines of Figs. 5, 10, 12, 14). One
figure per metric against the first axis, one line per combination of the
other axes; a table of every point; ``runs.csv``.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

from beobot_drake.experiments.markdown import ci_cell, number, table
from beobot_drake.experiments.report_figures import metric_vs_value
from beobot_drake.experiments.results import (
    RunResult,
    chain_slug,
    flat_row,
    metric_applies,
    write_runs_csv,
)
from beobot_drake.experiments.statistics import median_ci
from beobot_drake.experiments.sweep_grid import SweepAxis, label_value

CHAIN_NAMES = ("camera -> motor_command", "lrf -> motor_command", "camera -> location")
# (row field, title, unit, scale): closed-loop metrics, then timing in ms.
SWEEP_METRICS = (
    ("loc_error_median_m", "localization error median", "m", 1.0),
    ("loc_error_max_m", "localization error max", "m", 1.0),
    ("lateral_dev_median_m", "lateral deviation median", "m", 1.0),
    ("avg_speed_mps", "average speed", "m/s", 1.0),
    ("distance_m", "distance driven", "m", 1.0),
    ("collisions", "at-fault collisions", "", 1.0),
    ("finished", "finished", "fraction", 1.0),
    *[(f"{chain_slug(c)}_{q}_s", f"{c} {q}", "ms", 1e3)
      for c in CHAIN_NAMES for q in ("median", "p95")],
)
FIGURES_DIR = "figures"


@dataclass(frozen=True)
class SweepMeta:
    axes: tuple[SweepAxis, ...]
    constants: tuple[str, ...]
    route: str
    crowd: str
    driver: str
    duration_s: float
    seeds: int
    wall_time_s: float = math.nan
    executor: str = ""


def _values(rows: list[dict], field: str, scale: float) -> list[float]:
    out = []
    for r in rows:
        v = r.get(field)
        if isinstance(v, bool):
            v = float(v)
        if r.get("status") == "failed" or not metric_applies(r, field):
            continue
        if isinstance(v, int | float) and math.isfinite(v):
            out.append(float(v) * scale)
    return out


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")


def _points(axes: tuple[SweepAxis, ...]) -> list[tuple]:
    return list(itertools.product(*([label_value(v) for v in a.values] for a in axes)))


def _at(rows: list[dict], axes: tuple[SweepAxis, ...], point: tuple) -> list[dict]:
    return [r for r in rows if all(r.get(a.key) == v for a, v in zip(axes, point, strict=True))]


def _figures(out: Path, rows: list[dict], meta: SweepMeta) -> list[str]:
    folder = out / FIGURES_DIR
    folder.mkdir(parents=True, exist_ok=True)
    first, rest = meta.axes[0], meta.axes[1:]
    xs = [label_value(v) for v in first.values]
    lines = []
    for field, title, unit, scale in SWEEP_METRICS:
        series = []
        for other in itertools.product(*([label_value(v) for v in a.values] for a in rest)):
            cis = [median_ci(_values(_at(rows, meta.axes, (x, *other)), field, scale))
                   for x in xs]
            if all(c.n == 0 for c in cis):
                continue
            label = ", ".join(f"{a.key}={v}" for a, v in zip(rest, other, strict=True))
            series.append((label, xs, [c.median for c in cis], [c.low for c in cis],
                           [c.high for c in cis]))
        if not series:
            continue
        name = f"sweep_{_slug(field)}.png"
        metric_vs_value(folder / name, series, first.key,
                        f"{title} ({unit})" if unit else title,
                        f"{title} vs {first.key} ({meta.route}, {meta.crowd} crowd, "
                        f"{meta.driver})")
        lines += [f"### {title}", "", f"![{title}]({FIGURES_DIR}/{name})", ""]
    return lines


def write_sweep_report(out: str | Path, results: list[RunResult], meta: SweepMeta) -> Path:
    """Write ``runs.csv``, ``figures/sweep_*.png`` and ``sweep.md`` under ``out``."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [flat_row(r) for r in results]
    write_runs_csv(out / "runs.csv", rows)
    failed = [r for r in results if r.status == "failed"]
    lines = [f"# Sweep: {' x '.join(a.key for a in meta.axes)}", "",
             f"{meta.route}, {meta.crowd} crowd, {meta.driver} driver, {meta.duration_s:g} s "
             f"per run, seeds 1-{meta.seeds}; {len(results)} runs, {len(failed)} failed; "
             f"executor {meta.executor or 'n/a'}, wall time {number(meta.wall_time_s, 1)} s."
             + (f" Constant overlays: `{' '.join(meta.constants)}`." if meta.constants else ""),
             "", "Cells: median over seeds [95% bootstrap CI] (n runs). Timing chains are each "
             "run's median or 95th percentile from its trace, in ms.", ""]
    for r in failed:
        lines.append(f"- failed `{r.key}` (seed {r.seed}): {(r.error or '')[:160]}")
    if failed:
        lines.append("")
    header = [a.key for a in meta.axes] + [f"{t} ({u})" if u else t
                                          for _, t, u, _ in SWEEP_METRICS]
    body = []
    for point in _points(meta.axes):
        at = _at(rows, meta.axes, point)
        cells = [ci_cell(median_ci(_values(at, f, s)), 3 if u == "ms" else 2)
                 for f, _, u, s in SWEEP_METRICS]
        body.append([str(v) for v in point] + cells)
    keep = [i for i in range(len(header))
            if i < len(meta.axes) or any(row[i] != "n/a" for row in body)]
    lines += ["## Table", "", table([header[i] for i in keep],
                                    [[row[i] for i in keep] for row in body]), ""]
    lines += ["## Figures", ""] + _figures(out, rows, meta)
    path = out / "sweep.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
