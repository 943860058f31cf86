"""``beobot soak`` (issue 14 §5): lap planning, the crowd stress overlays, the per-lap report.

The soak itself (10 km, hours) runs in ``make soak``, not here: a fake
``simulate`` stands in for the laps.
"""

import json

import pytest

from beobot_drake.apps import soak_app
from beobot_drake.cli import main
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.termination import Terminated
from beobot_drake.world.crowd import table1_density

LENGTHS = {"LIBR": 511.3, "PROF": 615.5, "ATHL": 401.2}


def test_laps_cycle_the_three_routes_until_the_distance():
    laps = soak_app.plan_laps(10_000.0, LENGTHS)
    assert [r for r, _ in laps[:4]] == ["LIBR", "PROF", "ATHL", "LIBR"]
    total = sum(length for _, length in laps)
    assert total >= 10_000.0 > total - laps[-1][1]
    assert soak_app.plan_laps(1.0, LENGTHS) == [("LIBR", 511.3)]
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="--distance"):
            soak_app.plan_laps(bad, LENGTHS)


def test_the_crowd_stress_is_twice_the_high_density_with_a_pool_to_match():
    overlays = soak_app.crowd_overlays("LIBR", 2.0)
    scenario = load_scenario(None, [*overlays, "route=LIBR"])
    assert scenario.crowd == "high"
    assert scenario.crowd_model.density_per_m == pytest.approx(2 * table1_density("LIBR", "high"))
    assert scenario.crowd_model.pool_size == 120
    with pytest.raises(ValueError, match="--crowd-factor"):
        soak_app.crowd_overlays("LIBR", 0.0)


def test_every_lap_is_reported_and_an_error_does_not_stop_the_soak(tmp_path, monkeypatch):
    calls = []

    def fake_simulate(scenario, options):
        calls.append(scenario.route)
        if scenario.route == "PROF":
            raise RuntimeError("render worker died")
        return {"finished": True, "stop_reason": "finished", "distance_m": 500.0,
                "sim_time_s": 600.0, "collisions": 0}

    monkeypatch.setattr(soak_app, "simulate", fake_simulate)
    code = main(["soak", "--distance", "1200", "--out", str(tmp_path), "--no-progress"])
    assert code == 1 and calls == ["LIBR", "PROF", "ATHL"]
    report = json.loads((tmp_path / "soak.json").read_text())
    assert [lap["route"] for lap in report["laps"]] == calls
    assert report["laps_finished"] == 2 and report["errors"] == 1 and not report["ok"]
    assert "RuntimeError: render worker died" in report["laps"][1]["error"]
    assert "render worker died" in (tmp_path / "lap_002_PROF.error.txt").read_text()
    assert all(lap["rss_mb"] > 10 for lap in report["laps"])


def test_a_bad_distance_is_a_usage_error(capsys):
    assert main(["soak", "--distance", "0", "--no-progress"]) == 2
    assert "--distance 0.0" in capsys.readouterr().err


def test_sigterm_ends_the_soak_not_only_the_lap(tmp_path, monkeypatch):
    calls = []

    def fake_simulate(scenario, options):
        calls.append(scenario.route)
        raise Terminated()

    monkeypatch.setattr(soak_app, "simulate", fake_simulate)
    assert main(["soak", "--distance", "1200", "--out", str(tmp_path), "--no-progress"]) == 143
    assert calls == ["LIBR"]
