"""``beobot`` command line: simulate, schedule, timing; bad input fails clearly."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from beobot_drake.cli import main
from beobot_drake.termination import Terminated, raise_if_stopped, stop_signals_unwind

REQUIRED_KEYS = {"route", "driver", "crowd", "seed", "sim_time_s", "wall_time_s", "rtf",
                 "distance_m", "avg_speed_mps", "collisions", "finished", "oracles"}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "athl"
    return out


def test_simulate_json_summary_and_outputs(run_dir, capsys):
    # The manual driver alone: localization beside it (and its training) is
    # test_vision_loop's; here the CLI plumbing is under test.
    code = main(["simulate", "--route", "ATHL", "--crowd", "high", "--duration", "2",
                 "--seed", "3", "--out", str(run_dir), "--json", "--no-progress",
                 "--set", "manual_driver.localize=false"])
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert REQUIRED_KEYS <= summary.keys()
    assert (summary["route"], summary["crowd"], summary["seed"]) == ("ATHL", "high", 3)
    assert summary["sim_time_s"] == pytest.approx(2.0)
    assert summary["rtf"] == pytest.approx(summary["sim_time_s"] / summary["wall_time_s"])
    assert summary["oracles"] == [] and summary["finished"] is False
    assert 0 < summary["distance_m"] < 2.0 * 0.9
    for name in ("trajectory.png", "timeline_fig14_all.png", "trace.csv", "schedule.csv",
                 "summary.json"):
        assert (run_dir / name).stat().st_size > 100, name
    assert json.loads((run_dir / "summary.json").read_text()) == summary
    assert not list(run_dir.parent.glob(".*partial*"))


def test_timing_reads_the_run_trace(run_dir, capsys):
    assert main(["timing", str(run_dir / "trace.csv"), "--window", "0.5", "1.5",
                 "--out", str(run_dir / "tl")]) == 0
    out = capsys.readouterr().out
    assert "lrf -> motor_command" in out
    assert (run_dir / "tl" / "timeline_fig14_all.png").exists()


def test_schedule_table(capsys):
    assert main(["schedule"]) == 0
    out = capsys.readouterr().out
    assert "after:lrf" in out and "manual_driver" in out and "camera" in out


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "--route", "NOPE"], "valid routes: LIBR, PROF, ATHL"),
    (["simulate", "--driver", "autonomous", "--oracle", "road,gps"], "unknown oracle"),
    (["simulate", "--set", "station.lrf.timing.latency.kind=sometimes"], "latency.kind"),
    (["schedule", "--set", "manual_driver.timing.period=0.1"], "does not match the period"),
])
def test_bad_input_exits_2_with_a_clear_message(argv, fragment, capsys, tmp_path):
    assert main([*argv, *(["--out", str(tmp_path / "o")] if argv[0] == "simulate" else [])]) == 2
    assert fragment in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_bad_scenario_file_names_the_file(tmp_path, capsys):
    f = tmp_path / "bad.yaml"
    f.write_text("station:\n  camera:\n    fov_deg: wide\n")
    assert main(["simulate", "--scenario", str(f), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "bad.yaml" in err and "fov_deg" in err and "wide" in err


def test_record_writes_a_static_meshcat_replay(tmp_path, capsys):
    html = tmp_path / "replay" / "run.html"
    assert main(["simulate", "--duration", "1", "--no-progress", "--out", str(tmp_path / "o"),
                 "--record", str(html), "--set", "station.camera.enabled=false"]) == 0
    text = html.read_text()
    assert len(text) > 100_000 and "meshcat" in text.lower()
    assert str(html) in capsys.readouterr().out


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_stop_signal_removes_the_partial_output_and_prints_one_line(tmp_path, signum, code):
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "beobot_drake.cli", "simulate", "--duration", "600",
         "--no-progress", "--out", str(out), "--set", "station.camera.enabled=false",
         "--set", "manual_driver.localize=false"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for _ in range(600):  # poll for the staging folder, at most 600 times
        if list(tmp_path.glob(".run.partial-*")):
            break
        assert proc.poll() is None, proc.stderr.read()
        time.sleep(0.2)
    else:
        pytest.fail("simulate never created its staging folder")
    time.sleep(1.0)  # into the simulation loop
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code
    name = signal.Signals(signum).name
    assert err.strip() == f"beobot: stopped by {name}"
    assert list(tmp_path.iterdir()) == []


def test_simulate_refuses_an_out_that_is_a_file_before_running(tmp_path, capsys,
                                                               monkeypatch):
    out = tmp_path / "out"
    out.write_text("mine")

    def too_late(*args, **kwargs):
        raise AssertionError("the world was loaded before --out was checked")

    # Before the world, training or the run: loading the world would already be too late.
    monkeypatch.setattr("beobot_drake.apps.simulate_job.load_world", too_late)
    assert main(["simulate", "--duration", "60", "--out", str(out)]) == 2
    assert f"output directory {out}: exists and is not a directory" in capsys.readouterr().err
    assert out.read_text() == "mine"


@pytest.mark.parametrize("signum, raised", [(signal.SIGTERM, Terminated),
                                            (signal.SIGINT, KeyboardInterrupt)])
def test_a_stop_signal_swallowed_in_a_callback_is_raised_again(signum, raised) -> None:
    # Drake may swallow an exception raised inside a Python callback; the loop asks again.
    with stop_signals_unwind():
        try:
            os.kill(os.getpid(), signum)
            time.sleep(0.5)
        except (Terminated, KeyboardInterrupt):
            pass  # what a swallowing caller does
        with pytest.raises(raised):
            raise_if_stopped()
    raise_if_stopped()  # outside the block nothing is pending
