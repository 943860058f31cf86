"""The report's figures in the style of the paper's Figs. 18, 21, 22, 23, 24 and 27.

Box plots as the paper draws them (§4.1, Fig. 18 caption): the median line,
the first and third quartiles, whiskers to the extremes or 1.5 IQR. The
samples are each run's 1 s window means (``loc_error_samples_m``,
``lateral_dev_samples_m``) pooled over seeds, as the paper pools its 1 s
windows; a run whose summary lacks them adds its median instead. Each
function returns the PNG's path, or None when no run has the data.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the headless backend

from beobot_drake.experiments.protocol import CROWD_LEVELS, PROTOCOL_ROUTES  # noqa: E402
from beobot_drake.experiments.results import RunResult  # noqa: E402

DRIVER_COLOURS = {"autonomous": "#4c72b0", "manual": "#dd8452"}
SPLIT_COLOURS = {"avoiding": "#c44e52", "not avoiding": "#55a868"}
TURN_COLOURS = {"left": "red", "right": "green", "straight": "gold"}


def run_samples(result: RunResult, field: str, fallback: str,
                flags: str | None = None, want: bool | None = None) -> list[float]:
    """A run's samples of ``field`` (where ``flags`` == ``want`` if given), else [fallback]."""
    s = result.summary or {}
    values = s.get(field)
    if isinstance(values, list):
        if flags is not None and want is not None:
            mask = s.get(flags)
            if not isinstance(mask, list) or len(mask) != len(values):
                return []
            values = [v for v, m in zip(values, mask, strict=True) if bool(m) == want]
        return [float(v) for v in values if v is not None and math.isfinite(float(v))]
    if flags is not None:
        return []  # a split needs the per-sample flags
    v = s.get(fallback)
    return [float(v)] if isinstance(v, int | float) and math.isfinite(float(v)) else []


def _box(ax, groups: list[tuple[str, list[float], str]], ylabel: str) -> None:
    data = [g[1] for g in groups]
    parts = ax.boxplot(data, whis=1.5, patch_artist=True, widths=0.6,
                       medianprops={"color": "black", "linewidth": 2})
    for patch, (_, _, colour) in zip(parts["boxes"], groups, strict=True):
        patch.set_facecolor(colour)
        patch.set_alpha(0.7)
    ax.set_xticks(range(1, len(groups) + 1), [g[0] for g in groups], rotation=45, ha="right",
                  fontsize=8)
    ax.set_ylabel(ylabel)
    ax.grid(axis="y", alpha=0.3)


def _save(fig, path: Path, title: str) -> Path:
    # Wrapped to the figure's width: a sweep's title (metric, key, route) runs long.
    width = max(30, int(fig.get_figwidth() * 12))
    fig.suptitle(textwrap.fill(title, width), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _grouped(results: list[RunResult], field: str, fallback: str, keys: list[tuple],
             colour_of, label_of, flags: str | None = None) -> list[tuple[str, list, str]]:
    groups = []
    for key in keys:
        label_keys, want = key[:-1], key[-1]
        values = []
        for r in results:
            if all(r.labels.get(k) == v for k, v in label_keys) and r.status != "failed":
                values += run_samples(r, field, fallback, flags, want)
        if values:
            groups.append((label_of(key), values, colour_of(key)))
    return groups


def _route_runs(results: list[RunResult]) -> list[RunResult]:
    return [r for r in results if r.labels.get("study") == "routes"]


def fig18_localization(path: Path, results: list[RunResult]) -> Path | None:
    """Localization error per route, crowd and driver, plus the totals per driver (Fig. 18)."""
    runs = _route_runs(results)
    keys = [((("route", route), ("crowd", crowd), ("driver", drv)), None)
            for route in PROTOCOL_ROUTES for crowd in CROWD_LEVELS for drv in DRIVER_COLOURS]
    keys = [k[0] + (k[1],) for k in keys] + [(("driver", d), None) for d in DRIVER_COLOURS]
    groups = _grouped(runs, "loc_error_samples_m", "loc_error_median_m", keys,
                      lambda k: DRIVER_COLOURS[dict(k[:-1])["driver"]],
                      lambda k: " ".join(str(v) for _, v in k[:-1]) if len(k) > 2
                      else f"total {dict(k[:-1])['driver']}")
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(10, 4.5))
    _box(ax, groups, "localization error (m)")
    return _save(fig, path, "Localization error per route, crowd and driver (cf. Fig. 18, §4.1)")


def fig21_lateral_shift(path: Path, results: list[RunResult]) -> Path | None:
    """Localization error at each lateral offset of the §4.1 study (Fig. 21)."""
    runs = [r for r in results if r.labels.get("study") == "lateral_shift"]
    offsets = sorted({float(r.labels["lateral_offset_m"]) for r in runs})
    groups = _grouped(runs, "loc_error_samples_m", "loc_error_median_m",
                      [(("lateral_offset_m", o), None) for o in offsets],
                      lambda k: "#8172b2", lambda k: f"{k[0][1]:g} m")
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    _box(ax, groups, "localization error (m)")
    ax.set_xlabel("lateral offset from the road centre")
    return _save(fig, path, "Localization error vs lateral offset, LIBR segment 1 "
                            "(cf. Fig. 21, §4.1)")


def _split_figure(path: Path, results: list[RunResult], field: str, flags: str, ylabel: str,
                  title: str) -> Path | None:
    runs = [r for r in _route_runs(results) if r.labels.get("driver") == "autonomous"]
    keys = [((("route", route), ("crowd", crowd)), want)
            for route in PROTOCOL_ROUTES for crowd in CROWD_LEVELS for want in (True, False)]
    keys = [k[0] + (k[1],) for k in keys]
    keys += [(("crowd", c), w) for c in CROWD_LEVELS for w in (True, False)]
    groups = _grouped(runs, field, "", keys,
                      lambda k: SPLIT_COLOURS["avoiding" if k[-1] else "not avoiding"],
                      lambda k: ("" if len(k) > 2 else "total ")
                      + " ".join(str(v) for _, v in k[:-1])
                      + (" avoid" if k[-1] else " no-avoid"), flags)
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(10, 4.5))
    _box(ax, groups, ylabel)
    return _save(fig, path, title)


def fig22_localization_avoidance(path: Path, results: list[RunResult]) -> Path | None:
    """Localization error during and outside obstacle avoidance (Fig. 22), autonomous runs."""
    return _split_figure(path, results, "loc_error_samples_m", "loc_error_samples_avoiding",
                         "localization error (m)",
                         "Localization error during obstacle avoidance (cf. Fig. 22, §4.1)")


def fig24_lateral(path: Path, results: list[RunResult]) -> Path | None:
    """Lateral deviation per route and crowd, and low vs high crowd (Fig. 24), autonomous."""
    runs = [r for r in _route_runs(results) if r.labels.get("driver") == "autonomous"]
    keys = [(("route", route), ("crowd", crowd), None)
            for route in PROTOCOL_ROUTES for crowd in CROWD_LEVELS]
    keys += [(("crowd", c), None) for c in CROWD_LEVELS]
    groups = _grouped(runs, "lateral_dev_samples_m", "lateral_dev_median_m", keys,
                      lambda k: "#4c72b0" if dict(k[:-1])["crowd"] == "low" else "#c44e52",
                      lambda k: " ".join(str(v) for _, v in k[:-1]) if len(k) > 2
                      else f"total {dict(k[:-1])['crowd']}")
    if not groups:
        return None
    fig, ax = plt.subplots(figsize=(8, 4.5))
    _box(ax, groups, "lateral deviation from the road centre (m)")
    return _save(fig, path, "Navigation error per route and crowd (cf. Fig. 24, §4.2)")


def fig27_lateral_avoidance(path: Path, results: list[RunResult]) -> Path | None:
    """Lateral deviation during and outside obstacle avoidance (Fig. 27), autonomous runs."""
    return _split_figure(path, results, "lateral_dev_samples_m", "lateral_dev_samples_avoiding",
                         "lateral deviation (m)",
                         "Navigation error during obstacle avoidance (cf. Fig. 27, §4.2)")


def turn_direction(turn_angle_deg: float) -> str:
    """Fig. 23's colours: left (> 20 deg), right (< -20 deg), else straight."""
    if turn_angle_deg > 20.0:
        return "left"
    if turn_angle_deg < -20.0:
        return "right"
    return "straight"


def fig23_turns(path: Path, results: list[RunResult]) -> Path | None:
    """Where the robot turned relative to the intersection centre (Fig. 23), autonomous runs.

    Each dot is one turn in the approach frame: x = lateral (left +), y = along
    the incoming road (past the centre +).
    """
    dots: dict[str, list[tuple[float, float]]] = {k: [] for k in TURN_COLOURS}
    for r in _route_runs(results):
        if r.labels.get("driver") != "autonomous":
            continue
        for t in (r.summary or {}).get("turns", []):
            if t.get("along_m") is None:
                continue
            dots[turn_direction(t["turn_angle_deg"])].append((t["lateral_m"], t["along_m"]))
    if not any(dots.values()):
        return None
    fig, ax = plt.subplots(figsize=(5, 5))
    ax.add_patch(plt.Circle((0, 0), 0.5, color="0.5", alpha=0.5))
    ax.annotate("", xy=(0, -0.6), xytext=(0, -2.5), arrowprops={"arrowstyle": "->", "lw": 2})
    for kind, pts in dots.items():
        if pts:
            xs, ys = zip(*pts, strict=True)
            ax.scatter(xs, ys, c=TURN_COLOURS[kind], label=f"{kind} ({len(pts)})",
                       edgecolors="k", s=30)
    ax.set_xlabel("lateral offset at the turn (m, left +)")
    ax.set_ylabel("along the approach (m, past the centre +)")
    reach = max([3.0] + [abs(v) + 0.5 for pts in dots.values() for xy in pts for v in xy])
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path, "Turn locations relative to the intersection (cf. Fig. 23, §4.1)")


Series = tuple[str, list, list[float], list[float], list[float]]


def metric_vs_value(path: Path, series: list[Series], xlabel: str, ylabel: str,
                    title: str) -> Path:
    """A swept metric: per series (label, xs, medians, CI lows, CI highs), the median over
    seeds with its 95% CI as error bars."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for label, xs, medians, lows, highs in series:
        numeric = all(isinstance(x, int | float) for x in xs)
        pos = list(xs) if numeric else list(range(len(xs)))
        err = [[max(0.0, m - lo) if math.isfinite(m - lo) else 0.0
                for m, lo in zip(medians, lows, strict=True)],
               [max(0.0, hi - m) if math.isfinite(hi - m) else 0.0
                for m, hi in zip(medians, highs, strict=True)]]
        ax.errorbar(pos, medians, yerr=err, marker="o", capsize=4, label=label or None)
        if not numeric:
            ax.set_xticks(pos, [str(x) for x in xs], rotation=30, ha="right", fontsize=8)
    if any(s[0] for s in series):
        ax.legend(fontsize=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    return _save(fig, path, title)
