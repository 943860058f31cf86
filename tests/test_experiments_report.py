"""report.md / sweep.md on small fixed tables: figures exist, numbers match hand computations."""

import csv
import math

import numpy as np
import pytest
from scipy import stats

from beobot_drake.experiments.markdown import ci_cell, p_value
from beobot_drake.experiments.report import ReportMeta, write_report
from beobot_drake.experiments.results import RunResult
from beobot_drake.experiments.statistics import median_ci
from beobot_drake.experiments.sweep_grid import SweepAxis
from beobot_drake.experiments.sweep_report import SweepMeta, write_sweep_report

ROUTES = ("LIBR", "PROF", "ATHL")
PNG = b"\x89PNG"


def _loc(route: str, crowd: str, seed: int) -> float:
    return {"LIBR": 1.0, "PROF": 0.6, "ATHL": 0.3}[route] + (0.2 if crowd == "high" else 0.0) \
        + 0.05 * seed


def _route_run(route: str, crowd: str, seed: int) -> RunResult:
    loc = _loc(route, crowd, seed)
    events = []
    if (route, crowd, seed) == ("LIBR", "high", 1):
        events = [{"time_s": 12.0, "other": "person_3", "kind": "person",
                   "robot_speed_mps": 0.45, "robot_at_fault": True},
                  {"time_s": 30.0, "other": "bench", "kind": "static",
                   "robot_speed_mps": 0.08, "robot_at_fault": True},
                  {"time_s": 40.0, "other": "person_4", "kind": "person",
                   "robot_speed_mps": 0.0, "robot_at_fault": False}]
    summary = {
        "route": route, "crowd": crowd, "driver": "autonomous", "seed": seed,
        "route_length_m": {"LIBR": 511.25, "PROF": 615.48, "ATHL": 401.16}[route],
        "sim_time_s": 600.0 + seed, "avg_speed_mps": 0.8 - 0.01 * seed,
        "avoidance_time_s": 10.0, "loc_error_median_m": loc, "loc_error_p75_m": loc + 0.2,
        "loc_error_max_m": loc + 1.0, "lateral_dev_median_m": 0.3 + 0.1 * seed,
        "collisions": sum(e["robot_at_fault"] for e in events), "finished": True,
        "collision_events": events,
        "loc_error_samples_m": [loc - 0.1, loc, loc + 0.1, loc + 0.5],
        "loc_error_samples_avoiding": [False, False, False, True],
        "lateral_dev_samples_m": [0.2, 0.3, 0.4, 1.2],
        "lateral_dev_samples_avoiding": [False, False, False, True],
        "turns": [{"node": "n1", "turn_angle_deg": -90.0, "along_m": 0.4, "lateral_m": -0.2,
                   "heading_error_deg": 3.0},
                  {"node": "n2", "turn_angle_deg": 0.0, "along_m": 0.0, "lateral_m": 0.1,
                   "heading_error_deg": 1.0}],
        "crowd_min_clearance_m": 0.4 + 0.1 * seed, "crowd_time_within_0p5m_s": 2.0 * seed,
        "path_length_ratio": 1.01,
        "wall_time_s": 100.0,
    }
    return RunResult({"study": "routes", "route": route, "crowd": crowd, "driver": "autonomous"},
                     seed, f"k{route}{crowd}{seed}", "ran", summary=summary)


LATERAL = {0.0: [0.5, 0.6, 0.7], 1.33: [1.5, 1.6, 1.9], 2.33: [0.6, 0.8, 1.0],
           3.33: [2.0, 2.5, 3.0]}


def _lateral_run(offset: float, seed: int) -> RunResult:
    samples = [v + 0.01 * seed for v in LATERAL[offset]]
    summary = {"route": "LIBR", "crowd": "low", "driver": "manual", "seed": seed,
               "loc_error_median_m": float(np.median(samples)), "loc_error_samples_m": samples,
               "lateral_dev_median_m": offset, "finished": False, "collisions": 0}
    return RunResult({"study": "lateral_shift", "route": "LIBR", "crowd": "low",
                      "driver": "manual", "lateral_offset_m": offset}, seed, f"lat{offset}{seed}",
                     "cached", summary=summary)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    results = [_route_run(r, c, s) for r in ROUTES for c in ("low", "high") for s in (1, 2)]
    results += [_lateral_run(o, s) for o in LATERAL for s in (1, 2)]
    results.append(RunResult({"study": "routes", "route": "PROF", "crowd": "low",
                              "driver": "manual"}, 1, "kfailed", "failed",
                             error="ValueError: start_offset_m beyond the end"))
    path = write_report(out, results, ReportMeta("Evaluation: test", executor="local",
                                                 wall_time_s=12.0))
    return out, path.read_text(), results


def test_report_figures_and_runs_csv_exist(report):
    out, text, results = report
    for name in ("fig18_localization", "fig21_lateral_shift", "fig22_localization_avoidance",
                 "fig23_turns", "fig24_lateral_deviation", "fig27_lateral_avoidance"):
        png = out / "figures" / f"{name}.png"
        assert png.read_bytes()[:4] == PNG, name
        assert f"figures/{name}.png" in text
    with open(out / "runs.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(results) == 21
    assert list(rows[0])[:4] == ["study", "route", "crowd", "driver"]
    fast = {r["key"]: r["collisions_fast"] for r in rows if r["status"] != "failed"}
    assert fast["kLIBRhigh1"] == "1" and fast["kATHLlow2"] == "0"
    assert "kfailed" in text and "start_offset_m beyond the end" in text


def test_per_condition_cells_are_medians_with_bootstrap_cis(report):
    _, text, _ = report
    values = [_loc("PROF", "high", s) for s in (1, 2)]
    assert np.median(values) == pytest.approx(0.875)
    row = f"| PROF | high | {ci_cell(median_ci(values))} |"
    assert row in text
    assert "0.88 [0.85, 0.90] (n=2)" in ci_cell(median_ci(values))
    # the paper's column: Table I speed for the condition
    assert "0.89 (Table I)" in text


def test_friedman_and_wilcoxon_p_values_by_hand(report):
    _, text, _ = report
    # loc error: LIBR > PROF > ATHL in every one of the 4 blocks (crowd x seed):
    # rank sums 12, 8, 4 -> chi2 = 12/(4*3*4) * (144+64+16) - 3*4*4 = 8
    chi2 = 12 / (4 * 3 * 4) * (12 ** 2 + 8 ** 2 + 4 ** 2) - 3 * 4 * 4
    assert chi2 == pytest.approx(8.0)
    p = math.exp(-chi2 / 2)  # chi-square survival with 2 degrees of freedom
    assert f"p = {p_value(p)} (statistic 8, n=4)" in text
    # high - low = +0.2 in all 6 pairs: exact two-sided signed-rank p = 2 / 2^6
    assert f"p = {p_value(2 / 64)} (statistic 0, n=6)" in text


def test_lateral_shift_rank_sums_by_hand(report):
    _, text, _ = report
    ref = [v + 0.01 * s for v in LATERAL[0.0] for s in (1, 2)]
    shifted = [v + 0.01 * s for v in LATERAL[1.33] for s in (1, 2)]
    # all 6 shifted windows rank above the 6 reference windows: rank sum 57 of 1..12
    z = (57 - 6 * 13 / 2) / math.sqrt(6 * 6 * 13 / 12)
    assert stats.ranksums(shifted, ref).statistic == pytest.approx(z)
    p = 2 * stats.norm.sf(z)
    assert f"p = {p_value(p)} (statistic {z:.3g}, n=12)" in text
    assert "p = 1.09e-07" in text  # the paper's Fig. 21 value beside ours


def test_collisions_listed_with_speed_and_the_fast_count(report):
    _, text, _ = report
    assert "2 at-fault collisions in all runs, 1 of them with the robot faster than 0.2 m/s" \
        in text
    assert "| person_3 | person | 0.450 |" in text
    assert "person_4" not in text  # not the robot's fault


def test_goals_and_crowd_tables(report):
    _, text, _ = report
    # loc median <= 0.5: only the ATHL low runs (0.35, 0.40) pass, 10 of 12 miss it
    goal_rows = [line for line in text.splitlines() if line.startswith("| localization median")]
    assert goal_rows and [c.strip() for c in goal_rows[0].split("|")[2:4]] == ["12", "10"]
    clearance = ci_cell(median_ci([0.5, 0.6]))
    assert f"| ATHL | low | autonomous | {clearance} |" in text


def test_sweep_report_table_and_figures(tmp_path):
    axis = SweepAxis("station.lrf.timing.period", ("0.05", "0.1"))
    results = []
    for period in (0.05, 0.1):
        for seed in (1, 2, 3):
            summary = {"avg_speed_mps": 0.8 - period - 0.01 * seed, "collisions": 0,
                       "finished": True, "distance_m": 50.0}
            timing = {"lrf -> motor_command": {"median_s": period / 2 + 0.001 * seed,
                                               "p95_s": period, "max_s": period, "count": 10}}
            results.append(RunResult({"study": "sweep", "route": "ATHL",
                                      "station.lrf.timing.period": period}, seed,
                                     f"s{period}{seed}", "ran", summary=summary, timing=timing))
    meta = SweepMeta(axes=(axis,), constants=(), route="ATHL", crowd="low",
                     driver="autonomous", duration_s=5.0, seeds=3)
    text = write_sweep_report(tmp_path, results, meta).read_text()
    for name in ("sweep_avg_speed_mps", "sweep_lrf_to_motor_command_median_s"):
        assert (tmp_path / "figures" / f"{name}.png").read_bytes()[:4] == PNG
    # lrf -> motor median at 0.1 s: per-run medians 51, 52, 53 ms -> median 52 ms
    assert ci_cell(median_ci([51.0, 52.0, 53.0]), 3).startswith("52.000 [")
    assert f"| 0.1 | {ci_cell(median_ci([0.69, 0.68, 0.67]))} |" in text
    assert ci_cell(median_ci([51.0, 52.0, 53.0]), 3) in text


def test_finished_does_not_apply_to_runs_stopped_at_their_duration(tmp_path):
    runs = [_route_run("ATHL", "low", s) for s in (1, 2)]
    runs[0].summary["finished"], runs[0].summary["stop_reason"] = False, "duration"
    runs[1].summary["finished"], runs[1].summary["stop_reason"] = False, "timeout"
    text = write_report(tmp_path, runs, ReportMeta("t")).read_text()
    row = [line for line in text.splitlines() if line.startswith("| finished |")][0]
    assert [c.strip() for c in row.split("|")[2:4]] == ["1", "1"]
    assert "ATHL low autonomous s2 (False)" in row


def test_turn_table_by_hand(report):
    _, text, _ = report
    # every autonomous run of a route has turns at (0.4, -0.2), 3 deg and (0, 0.1), 1 deg
    assert "| LIBR | autonomous | 8 | 0.20 | 0.15 | 2.0 | 3.0 |" in text
