"""``OUT/report.md`` of ``beobot evaluate``: the paper's §4 tables, tests and figures for our runs.

Sections: the runs and failures; a Table I analogue per route and crowd;
per-condition median and 95% bootstrap CI over seeds of each metric of
``paper_reference.METRICS`` with the paper's figure beside it; the goals of
issue 12 and the runs that miss them; the statistical tests (Friedman across
routes, Wilcoxon signed-rank between crowd levels); the lateral-shift study
(§4.1, Fig. 21, Wilcoxon rank-sum against 0 m); every at-fault collision with
the robot's speed; the crowd-navigation metrics; and box plots in the style of
Figs. 18, 21, 22, 23, 24 and 27. ``runs.csv`` holds every run's scalars.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from beobot_drake.experiments import report_figures as figs
from beobot_drake.experiments.markdown import ci_cell, number, p_value, table, test_cell
from beobot_drake.experiments.paper_reference import (
    CROWD_METRICS,
    FIG21_RANKSUM_P,
    GOALS,
    METRICS,
    TABLE1,
    TABLE1_LENGTH_M,
)
from beobot_drake.experiments.protocol import (
    CROWD_LEVELS,
    LATERAL_OFFSETS_M,
    PROTOCOL_DRIVERS,
    PROTOCOL_ROUTES,
    STUDY_LATERAL,
    STUDY_ROUTES,
)
from beobot_drake.experiments.results import (
    FAST_CONTACT_MPS,
    RunResult,
    at_fault_events,
    flat_row,
    metric_applies,
    write_runs_csv,
)
from beobot_drake.experiments.statistics import (
    friedman_routes,
    median_ci,
    ranksum,
    wilcoxon_crowd,
)

FIGURES_DIR = "figures"
TESTED_METRICS = (("loc_error_median_m", "localization error median"),
                  ("lateral_dev_median_m", "lateral deviation median"),
                  ("avg_speed_mps", "average speed"))


@dataclass(frozen=True)
class ReportMeta:
    title: str
    command_overlays: tuple[str, ...] = ()
    wall_time_s: float = math.nan
    executor: str = ""


def _values(rows: list[dict], metric: str, **where) -> list[float]:
    out = []
    for r in rows:
        if r.get("status") == "failed" or any(r.get(k) != v for k, v in where.items()):
            continue
        if not metric_applies(r, metric):
            continue
        v = r.get(metric)
        if isinstance(v, bool):
            v = float(v)
        if isinstance(v, int | float) and math.isfinite(float(v)):
            out.append(float(v))
    return out


def _runs_section(results: list[RunResult], rows: list[dict], meta: ReportMeta) -> list[str]:
    done = [r for r in results if r.status != "failed"]
    failed = [r for r in results if r.status == "failed"]
    sim = sum(float(r.get("sim_time_s", 0.0) or 0.0) for r in rows if r["status"] == "ran")
    lines = [f"# {meta.title}", "",
             f"{len(results)} runs: {len(done)} done "
             f"({sum(r.status == 'cached' for r in results)} from the cache), "
             f"{len(failed)} failed. Executor: {meta.executor or 'n/a'}; wall time of this "
             f"command {number(meta.wall_time_s, 1)} s; {number(sim, 1)} simulated seconds run "
             f"now ({number(sim / meta.wall_time_s if meta.wall_time_s > 0 else math.nan)} "
             "simulated s per wall s)." + (f" Overlays: `{' '.join(meta.command_overlays)}`."
                       if meta.command_overlays else ""), "",
             "Every value below is the median over seeds with its 95% percentile-bootstrap "
             "CI (2000 resamples, fixed generator seed) and the number of runs. `runs.csv` "
             "has every run's scalar summary fields; `runs/<key>/` holds each run's files.", ""]
    if failed:
        lines += ["## Failed runs", "", table(
            ["key", "labels", "seed", "error"],
            [[f"`{r.key}`", _labels(r.labels), str(r.seed), (r.error or "")[:160]]
             for r in failed]), "",
                  "Each failed run's traceback is in `runs/<key>/error.txt`; rerunning the "
                  "command retries it.", ""]
    return lines


def _labels(labels: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in labels.items() if k != "study")


def _table1(rows: list[dict]) -> list[str]:
    body = []
    for route in PROTOCOL_ROUTES:
        for crowd in CROWD_LEVELS:
            where = {"study": STUDY_ROUTES, "route": route, "crowd": crowd}
            length = _values(rows, "route_length_m", **where)
            if not length:
                continue
            ref = TABLE1[(route, crowd)]
            body.append([route, crowd, f"{number(length[0])} ({TABLE1_LENGTH_M[route]})",
                         f"{ci_cell(median_ci(_values(rows, 'sim_time_s', **where)), 1)} "
                         f"({ref['time_s']})",
                         f"{ci_cell(median_ci(_values(rows, 'avg_speed_mps', **where)))} "
                         f"({ref['speed_mps']})",
                         f"{ci_cell(median_ci(_values(rows, 'avoidance_time_s', **where)), 1)}"
                         f" ({ref['avoidance_s']})",
                         str(len(_values(rows, "route_length_m", **where)))])
    if not body:
        return []
    return ["## Table I analogue (§4, Table I)", "",
            "All drivers together; the paper's value in parentheses (its autonomous "
            "traversals).", "",
            table(["route", "crowd", "length m", "duration s", "avg speed m/s",
                   "avoidance time s", "runs"], body), ""]


def _metric_tables(rows: list[dict]) -> list[str]:
    drivers = [d for d in PROTOCOL_DRIVERS
               if _values(rows, "sim_time_s", study=STUDY_ROUTES, driver=d)]
    if not drivers:
        return []
    lines = ["## Per condition (median [95% CI] over seeds)", ""]
    for metric, title, unit, paper, where in METRICS:
        body = []
        for route in PROTOCOL_ROUTES:
            for crowd in CROWD_LEVELS:
                cells = [ci_cell(median_ci(_values(rows, metric, study=STUDY_ROUTES,
                                                   route=route, crowd=crowd, driver=d)))
                         for d in drivers]
                if all(c == "n/a" for c in cells):
                    continue
                ref = paper
                if metric == "avg_speed_mps":
                    ref = f"{TABLE1[(route, crowd)]['speed_mps']} (Table I)"
                body.append([route, crowd, *cells, ref])
        if body:
            lines += [f"### {title}{f' ({unit})' if unit else ''} — paper: {where}", "",
                      table(["route", "crowd", *drivers, "paper"], body), ""]
    return lines


def _meets(value: object, op: str, limit: object) -> bool:
    if op == "<=":
        return value <= limit
    if op == ">=":
        return value >= limit
    return value == limit


def _goal_failures(rows: list[dict]) -> list[str]:
    body = []
    for metric, op, limit, text in GOALS:
        misses, checked = [], 0
        for r in rows:
            if r.get("status") == "failed" or r.get("study") != STUDY_ROUTES:
                continue
            v = r.get(metric)
            if v is None or v == "" or not metric_applies(r, metric):
                continue
            checked += 1
            if not _meets(v, op, limit):
                misses.append(f"{r['route']} {r['crowd']} {r['driver']} s{r['seed']} "
                              f"({v if isinstance(v, bool) else number(v)})")
        body.append([text, str(checked), str(len(misses)), "; ".join(misses) or "none"])
    return ["## Goals (issue 12)", "",
            "Over the route runs that report the metric (`finished` only for runs not stopped "
            "at a `duration`).", "",
            table(["goal", "runs checked", "runs missing it", "which"], body), ""]


def _tests(rows: list[dict]) -> list[str]:
    route_rows = [r for r in rows if r.get("study") == STUDY_ROUTES and r["status"] != "failed"]
    if not route_rows:
        return []
    body = []
    for metric, name in TESTED_METRICS:
        body.append([name, test_cell(friedman_routes(route_rows, metric, PROTOCOL_ROUTES)),
                     test_cell(wilcoxon_crowd(route_rows, metric))])
    return ["## Statistical tests (§4.1, §4.2; scipy.stats)", "",
            "Friedman across the three routes: one block per (crowd, driver, seed) that has "
            "a run on every route, so the routes are compared within a block. Wilcoxon "
            "signed-rank between crowd levels: pairs are the low- and high-crowd runs of the "
            "same route, driver and seed (the same random seed; the crowds drawn from it "
            "differ with the density). Each test is on the per-run value of the metric. The "
            "paper tests its 1 s samples and finds p < 0.005 for routes and crowds (§4.1).",
            "", table(["metric", "Friedman across routes", "Wilcoxon low vs high crowd"], body),
            ""]


def _lateral(results: list[RunResult]) -> list[str]:
    runs = [r for r in results if r.labels.get("study") == STUDY_LATERAL
            and r.status != "failed"]
    if not runs:
        return []

    def samples(offset: float) -> tuple[list[float], bool]:
        pooled, all_samples = [], True
        for r in runs:
            if float(r.labels["lateral_offset_m"]) != offset:
                continue
            s = r.summary or {}
            if isinstance(s.get("loc_error_samples_m"), list):
                pooled += [float(v) for v in s["loc_error_samples_m"]]
            else:
                all_samples = False
                if isinstance(s.get("loc_error_median_m"), int | float):
                    pooled.append(float(s["loc_error_median_m"]))
        return pooled, all_samples

    ref, ref_full = samples(0.0)
    body = []
    for offset in LATERAL_OFFSETS_M:
        vals, full = samples(offset)
        medians = [float((r.summary or {}).get("loc_error_median_m", math.nan)) for r in runs
                   if float(r.labels["lateral_offset_m"]) == offset]
        lat = [float((r.summary or {}).get("lateral_dev_median_m", math.nan)) for r in runs
               if float(r.labels["lateral_offset_m"]) == offset]
        test = "reference" if offset == 0.0 else test_cell(ranksum(vals, ref))
        paper = "reference" if offset == 0.0 else f"p = {p_value(FIG21_RANKSUM_P[offset])}"
        body.append([f"{offset:g}", str(len(medians)), ci_cell(median_ci(lat)),
                     ci_cell(median_ci(medians)), number(_median(vals)),
                     f"{len(vals)} {'windows' if full else 'values'}", test, paper])
    return ["## Lateral shift (§4.1, Fig. 21)", "",
            "Manual runs on LIBR's first segment, low crowd, at each lateral offset. The "
            "rank-sum test (scipy.stats.ranksums) compares each offset's samples with 0 m's: "
            "the 1 s window means of every seed pooled, as the paper pools its windows "
            "(independent samples, not paired). Where a summary lacks the window means its "
            "median stands in.", "",
            table(["offset m", "runs", "lateral dev median m", "loc error median m (per run)",
                   "loc error median m (pooled)", "samples", "rank-sum vs 0 m", "paper"], body),
            ""]


def _median(values: list[float]) -> float:
    return median_ci(values).median


def _collisions(results: list[RunResult]) -> list[str]:
    body = []
    for r in results:
        for e in at_fault_events(r.summary):
            body.append([f"`{r.key}`", _labels(r.labels), str(r.seed), number(e.get("time_s"), 1),
                         str(e.get("other")), str(e.get("kind")),
                         number(e.get("robot_speed_mps"), 3)])
    fast = sum(float(row[-1]) > FAST_CONTACT_MPS for row in body if row[-1] != "n/a")
    lines = ["## At-fault collisions (§4.2: our interventions)", "",
             f"{len(body)} at-fault collisions in all runs, {fast} of them with the robot "
             f"faster than {FAST_CONTACT_MPS} m/s at contact. Attribution is unchanged "
             "(beobot_drake/world/collision_log.py): the robot is at fault when the point of "
             "its body at the contact moved toward the other geometry faster than 0.05 m/s.",
             ""]
    if body:
        lines += [table(["run", "condition", "seed", "time s", "other", "kind",
                         "robot speed m/s"], body), ""]
    return lines


def _crowd(rows: list[dict]) -> list[str]:
    drivers = PROTOCOL_DRIVERS
    body = []
    for route in PROTOCOL_ROUTES:
        for crowd in CROWD_LEVELS:
            for d in drivers:
                where = {"study": STUDY_ROUTES, "route": route, "crowd": crowd, "driver": d}
                cells = [ci_cell(median_ci(_values(rows, m, **where))) for m, _, _ in
                         CROWD_METRICS]
                if all(c == "n/a" for c in cells):
                    continue
                body.append([route, crowd, d, *cells])
    if not body:
        return []
    return ["## Crowd navigation (social-navigation benchmark metrics)", "",
            "Closest approach: the smallest gap between the robot's 60 x 60 cm footprint and "
            "a person's body circle over the run. Time within 0.5 m: seconds with a person "
            "closer than 0.5 m to the footprint. Path length / route length: the distance "
            "driven over the route arc length covered. Not in the paper.", "",
            table(["route", "crowd", "driver", *[f"{t} ({u})" if u else t
                                                 for _, t, u in CROWD_METRICS]], body), ""]


def _turns(results: list[RunResult]) -> list[str]:
    body = []
    for route in PROTOCOL_ROUTES:
        for driver in PROTOCOL_DRIVERS:
            turns = [t for r in results if r.labels.get("study") == STUDY_ROUTES
                     and r.labels.get("route") == route and r.labels.get("driver") == driver
                     for t in (r.summary or {}).get("turns", [])]
            if not turns:
                continue
            located = [t for t in turns if t.get("along_m") is not None]
            body.append([route, driver, str(len(turns)),
                         number(_median([abs(t["along_m"]) for t in located])),
                         number(_median([abs(t["lateral_m"]) for t in located])),
                         number(_median([abs(t["heading_error_deg"]) for t in turns]), 1),
                         number(max(abs(t["heading_error_deg"]) for t in turns), 1)])
    if not body:
        return []
    return ["## Turns (§4.1, Fig. 23)", "",
            "At every route node a run passed: where the robot was when its heading had "
            "turned half the node's angle (along the approach and lateral, relative to the "
            "node), and its heading error against the outgoing road 5 m past the node. The "
            "paper plots the turn locations only (Fig. 23).", "",
            table(["route", "driver", "nodes", "|along| median m", "|lateral| median m",
                   "|heading error| median deg", "max deg"], body), ""]


FIGURES = (
    ("fig18_localization.png", figs.fig18_localization, "Fig. 18 (§4.1)"),
    ("fig21_lateral_shift.png", figs.fig21_lateral_shift, "Fig. 21 (§4.1)"),
    ("fig22_localization_avoidance.png", figs.fig22_localization_avoidance, "Fig. 22 (§4.1)"),
    ("fig23_turns.png", figs.fig23_turns, "Fig. 23 (§4.1)"),
    ("fig24_lateral_deviation.png", figs.fig24_lateral, "Fig. 24 (§4.2)"),
    ("fig27_lateral_avoidance.png", figs.fig27_lateral_avoidance, "Fig. 27 (§4.2)"),
)


def write_figures(out: Path, results: list[RunResult]) -> list[str]:
    """Draw every figure with data into ``out/figures``; return the report's lines."""
    folder = out / FIGURES_DIR
    folder.mkdir(parents=True, exist_ok=True)
    lines = ["## Figures", ""]
    for name, draw, ref in FIGURES:
        path = draw(folder / name, results)
        if path is None:
            (folder / name).unlink(missing_ok=True)
            lines += [f"- {ref}: no run has the data for it.", ""]
        else:
            lines += [f"![{ref}]({FIGURES_DIR}/{name})", ""]
    return lines + [""]


def write_report(out: str | Path, results: list[RunResult], meta: ReportMeta) -> Path:
    """Write ``runs.csv``, ``figures/*.png`` and ``report.md`` under ``out``; return the report."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = [flat_row(r) for r in results]
    write_runs_csv(out / "runs.csv", rows)
    lines = _runs_section(results, rows, meta)
    lines += _table1(rows) + _metric_tables(rows) + _goal_failures(rows) + _tests(rows)
    lines += _lateral(results) + _turns(results) + _collisions(results) + _crowd(rows)
    lines += write_figures(out, results)
    path = out / "report.md"
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
