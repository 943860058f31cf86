"""Fault injection closed loop (issue 14, part 1): the brain's response to each fault kind.

Short autonomous runs on ATHL (at most 30 s sim, no crowd). The camera is off
and the road and location oracles drive where the camera is not the point;
the camera run uses the location oracle only, so no vision training is
needed. Every run must end with 0 robot-at-fault collisions, and each fault
either with a safe stop (speed 0 within ``STOP_WITHIN_S`` of the fault's
start: detection within the watchdog's window plus braking from 0.85 m/s at
the drive's 1 m/s^2, about 1.4 s measured) whose ``stop_reason`` names the
fault, or with the robot driving on as the summary says.
"""

import json

import pytest

from beobot_drake.apps.simulate_job import SimulateOptions, simulate
from beobot_drake.cli import main
from beobot_drake.scenario_loading import load_scenario

BASE = ["driver=autonomous", "route=ATHL", "crowd_model.density_per_m=1e-9",
        "crowd_model.vehicle_pool_size=0"]
NO_CAMERA = ["oracles=[road,location]", "station.camera.enabled=false"]
STOP_WITHIN_S = 2.0


def _run(tmp_path, overlays: list[str], faults: list[str], duration: float) -> dict:
    scenario = load_scenario(None, [*BASE, *overlays, f"duration={duration}"])
    scenario.faults = faults
    out = tmp_path / "run"
    summary = simulate(scenario, SimulateOptions(out=str(out), progress=False))
    assert json.loads((out / "summary.json").read_text())["faults"] == summary["faults"]
    assert summary["collisions"] == 0
    return summary


def _by_spec(summary: dict) -> dict[str, dict]:
    return {f["spec"]: f for f in summary["faults"]}


def _stopped_and_resumed(entry: dict, start: float) -> None:
    assert entry["safe_stop"] and entry["noticed_s"] is not None, entry
    assert entry["speed_zero_s"] - start <= STOP_WITHIN_S, entry
    assert entry["resumed_s"] is not None, entry


def test_every_lrf_fault_stops_the_robot_and_the_last_one_ends_the_run(tmp_path, capsys):
    faults = ["lrf:lost@3+3", "lrf:nan@8+3", "lrf:zero@13+3", "lrf:short@18"]
    s = _run(tmp_path, NO_CAMERA, faults, 30.0)
    report = _by_spec(s)
    for spec, start in zip(faults[:3], (3.0, 8.0, 13.0), strict=True):
        _stopped_and_resumed(report[spec], start)
    last = report["lrf:short@18"]
    assert last["safe_stop"] and last["speed_zero_s"] - 18.0 <= STOP_WITHIN_S
    assert last["resumed_s"] is None
    assert "expected 1081 beams, got 5" in last["noticed_by"]
    # Held stopped with no fault due to end: the run ends and says why.
    assert s["stop_reason"] == "safe_stop: laser_scan lost (fault lrf:short@18)"
    assert s["sim_time_s"] < 30.0 and s["safety"]["rejected"]["laser_scan"] > 0
    printed = capsys.readouterr().out
    assert "fault: lrf:zero@13+3: noticed at 13.05 s by watchdog" in printed


def test_without_an_lrf_the_robot_never_moves_and_the_summary_says_why(tmp_path):
    s = _run(tmp_path, [*NO_CAMERA, "station.lrf.enabled=false"], [], 30.0)
    assert s["distance_m"] < 0.01 and s["sim_time_s"] < 10.0
    assert s["stop_reason"] == ("safe_stop: laser_scan lost (station.lrf.enabled = false: no "
                                "LRF guards against collisions)")
    assert s["safety"]["missing_sensors"] == ["laser_scan"]


def test_an_imu_that_sends_one_sample_stops_the_robot(tmp_path):
    s = _run(tmp_path, [*NO_CAMERA, "station.imu.timing.period=1000"], [], 30.0)
    assert s["distance_m"] < 0.5 and s["lateral_dev_p95_m"] < 0.5
    assert s["stop_reason"] == ("safe_stop: imu lost (no accepted data within its staleness "
                                "window)")


def test_imu_faults_lost_and_biased_stop_a_stuck_gyro_drives_on(tmp_path):
    faults = ["imu:lost@3+3", "imu:bias=30@8+3", "imu:stuck@13+10"]
    s = _run(tmp_path, NO_CAMERA, faults, 25.0)
    report = _by_spec(s)
    _stopped_and_resumed(report["imu:lost@3+3"], 3.0)
    _stopped_and_resumed(report["imu:bias=30@8+3"], 8.0)
    assert "from the gyro's prediction" in report["imu:bias=30@8+3"]["noticed_by"]
    # On a straight road the stuck gyro reads what it should (about 0): the compass
    # still steers, and the robot keeps to the road.
    stuck = report["imu:stuck@13+10"]
    assert not stuck["safe_stop"] and stuck["driven_during_fault_m"] > 5.0
    assert s["lateral_dev_p95_m"] < 0.5


def test_encoder_faults_lost_stops_slip_drives_on_a_reset_ends_the_run(tmp_path):
    faults = ["encoders:lost@3+3", "encoders:slip@8+6", "encoders:reset@16"]
    s = _run(tmp_path, NO_CAMERA, faults, 30.0)
    report = _by_spec(s)
    _stopped_and_resumed(report["encoders:lost@3+3"], 3.0)
    # One wheel 20 % fast: plausible counts, the compass holds the heading.
    slip = report["encoders:slip@8+6"]
    assert not slip["safe_stop"] and slip["driven_during_fault_m"] > 3.0
    reset = report["encoders:reset@16"]
    assert reset["safe_stop"] and reset["speed_zero_s"] - 16.0 <= STOP_WITHIN_S
    assert "ticks/s" in reset["noticed_by"]
    assert s["stop_reason"] == "safe_stop: wheel_encoders lost (fault encoders:reset@16)"
    assert s["lateral_dev_p95_m"] < 0.5


def test_an_overrun_and_a_kidnap_do_not_stop_the_robot(tmp_path):
    s = _run(tmp_path, NO_CAMERA, ["path_planner:overrun@3+3", "kidnap:move=15@8"], 15.0)
    report = _by_spec(s)
    assert not report["path_planner:overrun@3+3"]["safe_stop"]
    kidnap = report["kidnap:move=15@8"]
    assert kidnap["outcome"].startswith("carried 15.0 m at 8.00 s")
    assert s["progress_m"] > 15.0 + 0.5 * 15.0  # the jump plus driving


def test_camera_faults_degrade_and_the_robot_drives_on_slower(tmp_path):
    faults = ["camera:lost@3+3", "camera:black@8+3", "camera:frozen@13+3"]
    s = _run(tmp_path, ["oracles=[location]"], faults, 20.0)
    for entry in s["faults"]:
        assert not entry["safe_stop"] and entry["reaction_s"] < 0.2, entry
        assert entry["watchdog_states_s"]["degraded"] >= 2.9, entry
        assert entry["driven_during_fault_m"] > 1.2  # on at up to 0.5 m/s, LRF guarding
    assert s["safety"]["watchdog_states_s"]["degraded"] == pytest.approx(9.0, abs=0.5)
    assert s["lateral_dev_p95_m"] < 1.0 and s["stop_reason"] == "duration"


def test_a_bad_fault_spec_fails_at_once_naming_the_spec_and_the_part(capsys):
    assert main(["simulate", "--fault", "camera:pink@1", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "--fault 'camera:pink@1': mode 'pink' of camera: valid modes are" in err
    assert main(["simulate", "--fault", "matcher:overrun@1", "--no-progress"]) == 2
    assert "no module 'matcher' in this run; modules: camera, lrf" in capsys.readouterr().err
