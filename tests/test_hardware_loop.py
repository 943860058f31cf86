"""Sim driver over memq -> hardware station -> brain, record -> replay, deploy, CLI.

The brain here is a small scan-reactive test brain defined in this file; the
navigation brain plugs into the same ``brain_factory`` hook.
"""

import argparse
import csv
import json

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from beobot_drake.apps.deploy_cli import add_subcommands
from beobot_drake.apps.deploy_job import with_measured_latencies
from beobot_drake.apps.record_replay import Recorder, log_origin_utime, replay_log
from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.sim_lcm_driver import MakeSimDriver
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.converters import decode_motor_command
from beobot_drake.hardware.lockstep import advance_lockstep, lockstep_clock
from beobot_drake.messages import MotorCommand
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.systems.timed import TimedModule
from beobot_drake.timing_config import periodic

OVERLAYS = ["station.camera.enabled=false", "route=ATHL", "crowd=low", "random_seed=2"]
LIVE_S = 3.0


class ScanBrain(TimedModule):
    """Drive on while the way ahead is clear, steer toward the more open side (test only)."""

    def __init__(self, trace) -> None:
        super().__init__(name="scan_brain", timing=periodic(20.0, latency=0.005, offset=0.0125),
                         subsystem="navigation", output_name="motor_command",
                         stamped_output=False, trace=trace)
        self.DeclareTimedAbstractInput("laser_scan")

    def compute(self, t: float, inputs: dict, memory: None,
                rng: None) -> tuple[MotorCommand, None]:
        scan = inputs["laser_scan"]
        if scan is None:
            return MotorCommand(t, 0.0, 0.0), None
        r = np.where(np.isfinite(scan.ranges) & (scan.ranges > 0), scan.ranges, scan.range_max)
        mid = len(r) // 2
        front = r[mid - 60:mid + 60].min()
        left, right = r[mid + 100:mid + 300].mean(), r[mid - 300:mid - 100].mean()
        return MotorCommand(scan.stamp, float(np.clip(0.4 * (front - 1.0), 0.0, 0.6)),
                            float(np.clip(0.05 * (left - right), -0.3, 0.3))), None


def scan_brain(builder, scenario, world, trace):
    brain = builder.AddSystem(ScanBrain(trace))
    return {"laser_scan": brain.GetInputPort("laser_scan")}, brain.GetOutputPort("motor_command")


def _commands(bus, channel, clock) -> list:
    out: list[MotorCommand] = []
    bus.Subscribe(channel, lambda d: out.append(decode_motor_command(d, channel, clock)[0]))
    return out


@pytest.fixture(scope="module")
def live(world, tmp_path_factory):
    """A lockstep rehearsal: the sim station as an LCM driver, the brain on the hardware station."""
    scenario = load_scenario(None, OVERLAYS)
    bus = DrakeLcm("memq://")
    driver = MakeSimDriver(scenario, world, bus)
    station = MakeStation(scenario, hardware=True, lcm=bus)
    loop = MakeLoop(station, scan_brain, scenario=scenario, world=world)
    hw = Simulator(loop.diagram)
    log = tmp_path_factory.mktemp("hw") / "live.lcmlog"
    recorder = Recorder(bus, log, clock=lockstep_clock(hw, loop.station.clock))
    commands = _commands(bus, "MOTOR_COMMAND", loop.station.clock)
    hw.Initialize()
    sim = make_simulator(driver, scenario)
    scans = []

    def compare_scans(t: float) -> None:
        if round(t * 1000) % 500 == 250:  # twice a second, between scans
            st = loop.station_system
            got = st.GetOutputPort("laser_scan").Eval(st.GetMyContextFromRoot(hw.get_context()))
            sst = driver.station.diagram
            ref = sst.GetOutputPort("laser_scan").Eval(sst.GetMyContextFromRoot(sim.get_context()))
            scans.append((got, ref))

    advance_lockstep([hw, sim], LIVE_S, step_us=1000, on_step=compare_scans)
    recorder.close()
    return scenario, world, driver, loop, commands, log, recorder, scans


def test_sim_driver_feeds_the_hardware_station_and_follows_the_commands(live):
    scenario, _, driver, loop, commands, _, _, scans = live
    assert len(scans) == 6
    for got, ref in scans:
        assert got.stamp == pytest.approx(ref.stamp, abs=1e-9)
        finite = np.isfinite(ref.ranges)
        np.testing.assert_allclose(got.ranges[finite], ref.ranges[finite], rtol=1e-6)
        assert np.array_equal(np.isnan(got.ranges), np.isnan(ref.ranges))
    counts = {k: i.latest for k, i in loop.station.inboxes.items()}
    assert counts["laser_scan"].accepted == round(LIVE_S * 20)
    assert all(r.rejected == 0 and r.dropped == 0 for r in counts.values())
    assert len(commands) == round(LIVE_S / 0.02) + 1
    assert driver.motor_inbox.latest.accepted == len(commands)
    gt = driver.station.ground_truth_log.array()
    travelled = np.sum(np.hypot(np.diff(gt[:, 1]), np.diff(gt[:, 2])))
    assert travelled > 1.0 and max(c.v for c in commands) == pytest.approx(0.6)
    assert driver.station.collision_log.count(robot_at_fault=True) == 0


def test_replay_gives_the_live_commands(live):
    scenario, world, _, loop, commands, log, recorder, _ = live
    assert log_origin_utime(log, "STATUS") == loop.station.clock.origin_utime
    report = replay_log(log, scenario, world, scan_brain)
    assert report.events == recorder.count
    replayed = [c for c in report.commands if c.stamp <= commands[-1].stamp + 1e-9]
    assert len(replayed) == len(commands)
    live_arr = np.array([(c.stamp, c.v, c.omega) for c in commands])
    replay_arr = np.array([(c.stamp, c.v, c.omega) for c in replayed])
    np.testing.assert_allclose(replay_arr, live_arr, rtol=0, atol=1e-12)
    assert np.count_nonzero(live_arr[:, 1]) > 0.8 * len(commands)  # not a trivial all-zero run
    brain_rows = report.loop.trace.released("scan_brain")
    assert len(brain_rows) >= 55 and all("laser_scan" in r.inputs for r in brain_rows[5:])


def test_deploy_latencies_are_measured_except_the_station():
    s = with_measured_latencies(load_scenario(None, []))
    assert s.manual_driver.timing.latency.kind == "measured"
    assert s.station.lrf.timing.latency.kind == "fixed"
    assert load_scenario(None, []).manual_driver.timing.latency.kind == "fixed"  # a copy


def _cli(argv: list[str], factory=scan_brain) -> int:
    parser = argparse.ArgumentParser(prog="beobot")
    add_subcommands(parser.add_subparsers(dest="command", required=True), factory)
    args = parser.parse_args(argv)
    return args.handler(args)


def test_deploy_cli_writes_the_trace_and_stops_without_sensors(tmp_path):
    out = tmp_path / "deploy"
    assert _cli(["deploy", "--lcm-url", "memq://", "--duration", "0.3", "--out", str(out),
                 "--set", "station.camera.enabled=false"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rtf"] == pytest.approx(1.0, abs=0.35)  # real time
    assert summary["motor_commands_sent"] >= 14
    assert summary["motor_commands_stopped"] == summary["motor_commands_sent"]  # no sensors
    with open(out / "trace.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["module"] == "scan_brain"]
    assert len(rows) >= 5
    assert (out / "schedule.csv").is_file()


def test_replay_cli_reports_commands_and_timing(live, tmp_path):
    *_, log, _, _ = live
    out = tmp_path / "replay"
    assert _cli(["replay", str(log), "--out", str(out)] + [
        a for o in OVERLAYS for a in ("--set", o)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    # The replay covers the whole live run; its speedup is a benchmark's
    # (benchmarks/bench_replay.py), not a test's.
    assert summary["sim_time_s"] >= LIVE_S and summary["motor_commands"] > 100
    with open(out / "commands.csv") as f:
        assert len(list(csv.DictReader(f))) == summary["motor_commands"]
    assert (out / "trace.csv").is_file()


def _replay_cli(log, out, capsys) -> tuple[dict, str]:
    assert _cli(["replay", str(log), "--out", str(out)] + [
        a for o in OVERLAYS for a in ("--set", o)]) == 0
    return json.loads((out / "summary.json").read_text()), capsys.readouterr().err


def test_a_log_cut_mid_event_replays_its_whole_events_and_warns(live, tmp_path, capsys):
    log = live[5]
    data = log.read_bytes()
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[:len(data) // 2])
    summary, err = _replay_cli(cut, tmp_path / "replay", capsys)
    assert 0 < summary["trailing_bytes"] and summary["events"] < live[6].count
    assert f"beobot replay: warning: {cut}: the log ends mid-event" in err


def test_an_event_stamped_out_of_time_order_is_skipped_and_counted(live, tmp_path, capsys):
    import lcm

    bad = tmp_path / "jump.lcmlog"
    out = lcm.EventLog(str(bad), "w")
    n = 0
    for i, event in enumerate(lcm.EventLog(str(live[5]), "r")):
        # One event 2 minutes ahead (the was an hour; a replay that follows it
        # simulates the gap, and 2 minutes keep a regression quick to fail).
        jump = 120_000_000 if i == 200 else 0
        out.write_event(event.timestamp + jump, event.channel, event.data)
        n += 1
    out.close()
    summary, err = _replay_cli(bad, tmp_path / "replay", capsys)
    assert summary["out_of_order"] == 1 and summary["events"] == n
    assert summary["sim_time_s"] < LIVE_S + 1.0  # not 2 minutes ahead
    assert (f"beobot replay: warning: {bad}: skipped 1 of {n} events stamped out of time "
            "order") in err


def test_time_ordered_skips_the_fewest_events():
    from beobot_drake.hardware.log_scan import time_ordered

    assert time_ordered([0, 1, 2, 3600, 4, 5]) == [True, True, True, False, True, True]
    assert time_ordered([0, 1, 2, -3600, 4, 5]) == [True, True, True, False, True, True]
    assert time_ordered([5, 5, 6]) == [True, True, True] and time_ordered([]) == []
    assert sum(time_ordered([9, 1, 2, 3, 0, 4])) == 4


def test_cli_errors_are_clear(capsys, tmp_path):
    assert _cli(["replay", str(tmp_path / "none.lcmlog")]) == 2
    assert "none.lcmlog: no such LCM log" in capsys.readouterr().err
    assert _cli(["deploy", "--lcm-url", "memq://", "--duration", "0.1"], factory=None) == 2
    assert "no brain is registered" in capsys.readouterr().err
    assert _cli(["driver", "camera", "--device", str(tmp_path / "x.mp4"),
                 "--lcm-url", "memq://"]) == 2
    assert "x.mp4" in capsys.readouterr().err


@pytest.mark.parametrize("url", ["garbage://x", "file:///nonexistent/bus.lcmlog"])
def test_a_bus_that_cannot_be_opened_fails_every_command(capsys, tmp_path, url):
    out, log = tmp_path / "deploy", tmp_path / "rec.lcmlog"
    no_camera = ["--set", "station.camera.enabled=false"]
    for argv in (["deploy", "--duration", "0.3", "--out", str(out), *no_camera],
                 ["record", str(log), "--duration", "0.2"],
                 ["driver", "sim", "--duration", "0.3", "--realtime-rate", "0", *no_camera]):
        assert _cli(argv + ["--lcm-url", url]) == 2
        assert f"beobot: error: LCM URL {url!r}: " in capsys.readouterr().err
    assert not out.exists() and not log.exists()


def test_a_live_command_refuses_a_log_as_its_bus(capsys, tmp_path):
    log = tmp_path / "bus.lcmlog"
    assert _cli(["record", str(tmp_path / "copy.lcmlog"), "--lcm-url",
                 f"file://{log}?mode=w", "--duration", "0.1"]) == 2
    assert "a file:// URL is a log, not a live bus" in capsys.readouterr().err


def test_deploy_refuses_an_out_that_is_a_file_before_running(capsys, tmp_path):
    out = tmp_path / "deploy"
    out.write_text("mine")
    assert _cli(["deploy", "--lcm-url", "memq://", "--duration", "30", "--out", str(out),
                 "--set", "station.camera.enabled=false"]) == 2
    assert f"output directory {out}: exists and is not a directory" in capsys.readouterr().err
    assert out.read_text() == "mine"


def test_driver_sim_and_record_cli_run_in_process(capsys, tmp_path):
    assert _cli(["driver", "sim", "--lcm-url", "memq://", "--duration", "0.5",
                 "--realtime-rate", "0", "--set", "station.camera.enabled=false"]) == 0
    facts = json.loads(capsys.readouterr().out)
    assert facts["sim_time_s"] == 0.5 and facts["commands_received"] == 0
    log = tmp_path / "empty.lcmlog"
    assert _cli(["record", str(log), "--lcm-url", "memq://", "--duration", "0.2"]) == 0
    assert log.is_file() and "record: 0 messages" in capsys.readouterr().out
