"""The real navigation brain on the hardware station (issue 6), against the sim driver over memq.

The brain is ``diagrams/brain.py``'s ``AddBrainToBuilder`` (trained by
``training_job.AddTrainedBrainToBuilder``), the factory ``beobot
deploy`` and ``beobot replay`` use. The camera is off on both sides
(``station.camera.enabled=false``): the sim driver publishes no ``CAMERA``
and the station has no ``camera_image`` port, so no vision artifacts are
needed. The brain then localizes by odometry-only Monte-Carlo localization
(§3.1 with no segment or landmark observations, Eq. 1 motion model only) and
keeps to the route direction (goal manager, §3.2.3) while the LRF grid map
(§3.2.2, Eq. 8) and the planner (§3.2.3) keep it clear of people.

One lockstep session (``beobot_drake/hardware/lockstep.py``, as in
``tests/test_hardware_loop.py``) serves the tests: 20 s of driving along the
first segment of ATHL, then the scans stop for ``GAP_S`` and come back. The
sim driver and the hardware loop sit on two ``memq://`` buses joined by a
relay that can hold back a channel; that is how the scans stop. The sim
driver's ground truth is used for evaluation only.
"""

import csv
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from beobot_drake.analysis.timing_report import timing_main
from beobot_drake.apps.record_replay import Recorder
from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.apps.training_job import AddTrainedBrainToBuilder
from beobot_drake.cli import main as beobot
from beobot_drake.config import Scenario
from beobot_drake.diagrams.loop import Loop, MakeLoop
from beobot_drake.diagrams.sim_lcm_driver import MakeSimDriver, SimDriver
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.converters import decode_motor_command
from beobot_drake.hardware.lockstep import advance_lockstep, lockstep_clock
from beobot_drake.hardware.safety_messages import STATE_OK, STATE_STALE, WatchdogStatus
from beobot_drake.hardware.status_codec import decode_status
from beobot_drake.messages import MotorCommand
from beobot_drake.scenario_loading import load_scenario

OVERLAYS = ["driver=autonomous", "station.camera.enabled=false", "route=ATHL", "crowd=low",
            "random_seed=2"]
SCANS_STOP_S = 20.0
GAP_S = 1.5
END_S = SCANS_STOP_S + GAP_S + 1.0


@dataclass
class Relay:
    """Forwards the sim driver's sensor channels to the station's bus and the commands back;
    channels in ``held`` are dropped (a sensor that went silent)."""

    driver_bus: DrakeLcm
    station_bus: DrakeLcm
    command_channel: str
    held: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self.driver_bus.SubscribeAllChannels(self._to_station)
        self.station_bus.Subscribe(self.command_channel,
                                   lambda data: self.driver_bus.Publish(self.command_channel, data))

    def _to_station(self, channel: str, data: bytes) -> None:
        if channel != self.command_channel and channel not in self.held:
            self.station_bus.Publish(channel, data)

    def pump(self) -> None:
        """Forward what the sim driver published this step before the station's next step, so
        the relay adds no delay. Commands need no pump: the station steps first, and the relay
        forwards them when its next step begins, before the sim driver's."""
        self.driver_bus.HandleSubscriptions(0)


@dataclass
class Session:
    scenario: Scenario
    driver: SimDriver
    loop: Loop
    log: Path
    recorder: Recorder
    commands: list[MotorCommand]  # as published by the station, after the watchdog
    statuses: list[WatchdogStatus]
    scan_arrivals: list[float]  # station diagram time of each relayed scan


@pytest.fixture(scope="module")
def live(world, tmp_path_factory) -> Session:
    scenario = load_scenario(None, OVERLAYS)
    ch = scenario.hardware.channels
    driver_bus, station_bus = DrakeLcm("memq://"), DrakeLcm("memq://")
    driver = MakeSimDriver(scenario, world, driver_bus)
    station = MakeStation(scenario, hardware=True, lcm=station_bus)
    loop = MakeLoop(station, AddTrainedBrainToBuilder, scenario=scenario, world=world)
    clock = loop.station.clock
    relay = Relay(driver_bus, station_bus, ch.motor_command)
    hw = Simulator(loop.diagram)
    log = tmp_path_factory.mktemp("hw_brain") / "live.lcmlog"
    recorder = Recorder(station_bus, log, clock=lockstep_clock(hw, clock))
    commands, statuses, scan_arrivals = [], [], []
    station_bus.Subscribe(ch.motor_command, lambda d: commands.append(
        decode_motor_command(d, ch.motor_command, clock)[0]))
    station_bus.Subscribe(ch.status, lambda d: statuses.append(
        decode_status(d, ch.status, clock)[0]))
    station_bus.Subscribe(ch.laser_scan, lambda d: scan_arrivals.append(
        hw.get_context().get_time()))
    hw.Initialize()
    sim = make_simulator(driver, scenario)

    def on_step(t: float) -> None:
        if SCANS_STOP_S - 1e-9 <= t < SCANS_STOP_S + GAP_S - 1e-9:
            relay.held.add(ch.laser_scan)
        else:
            relay.held.discard(ch.laser_scan)
        relay.pump()

    advance_lockstep([hw, sim], END_S, step_us=1000, on_step=on_step)
    recorder.close()
    return Session(scenario, driver, loop, log, recorder, commands, statuses, scan_arrivals)


def _array(commands) -> np.ndarray:
    return np.array([(c.stamp, c.v, c.omega) for c in commands])


def test_real_brain_drives_along_the_route_segment_over_lcm(live):
    gt = live.driver.station.ground_truth_log.array()
    route = live.driver.route
    driving = gt[gt[:, 0] <= SCANS_STOP_S]
    s, lateral, _, _ = route.project(driving[:, 1:3])
    assert s[-1] - s[0] >= 10.0
    assert s[-1] < route.segment_s[1]  # still on the first segment, ATHL_1
    assert np.max(np.abs(lateral)) < 1.0  # odometry only: the compass bias lets it drift a bit
    assert live.driver.station.collision_log.count(robot_at_fault=True) == 0
    # Every command went through the watchdog to the sim's motor controller, and moved it.
    cmd = _array(live.commands)
    limits = live.scenario.hardware.limits
    assert live.driver.motor_inbox.latest.accepted == len(cmd)
    assert live.driver.motor_inbox.latest.rejected == 0
    before = cmd[cmd[:, 0] <= SCANS_STOP_S]
    assert np.count_nonzero(before[:, 1]) > 0.85 * len(before)
    assert 0.5 < before[:, 1].max() <= limits.max_speed
    # The brain read the relayed sensors: the grid map saw the scans, the planner ran at 20 Hz.
    trace = live.loop.trace
    assert sum("laser_scan" in r.inputs for r in trace.released("grid_map")) > 300
    assert len(trace.released("path_planner")) >= 20 * END_S - 2
    scans = live.loop.station.inboxes["laser_scan"].latest
    assert scans.accepted == len(live.scan_arrivals) and scans.rejected == 0
    assert scans.dropped == round(GAP_S / live.scenario.station.lrf.timing.period)


def test_watchdog_stops_the_real_brain_when_the_scans_stop(live):
    scenario = live.scenario
    wd, period = scenario.hardware.watchdog, scenario.station.lrf.timing.period
    bound = wd.stale_factor * period + wd.period + scenario.hardware.command_period
    last_scan = max(t for t in live.scan_arrivals if t < SCANS_STOP_S + 1e-9)
    cmd = _array(live.commands)
    in_gap = cmd[(cmd[:, 0] > last_scan) & (cmd[:, 0] < SCANS_STOP_S + GAP_S)]
    moving = in_gap[:, 1] != 0.0
    first_zero = in_gap[np.argmin(moving), 0]
    stop_time = first_zero - last_scan
    # Not before the scan is stale, and within the stated bound; then zero until it is back.
    assert wd.stale_factor * period < stop_time <= bound + 1e-9
    assert not np.any(moving[in_gap[:, 0] >= first_zero])
    assert np.any(moving[in_gap[:, 0] < first_zero])  # the brain was driving until then
    stale = [s for s in live.statuses if first_zero < s.stamp < SCANS_STOP_S + GAP_S]
    assert stale and all(s.state == STATE_STALE and s.stale == ("laser_scan",) for s in stale)
    assert all(s.command_v > 0.0 and s.output_v == 0.0 for s in stale)  # the brain still asks
    # The robot stops, and drives on once the scans are back.
    gt = live.driver.station.ground_truth_log.array()
    assert abs(gt[np.searchsorted(gt[:, 0], SCANS_STOP_S + GAP_S), 4]) < 0.05
    after = cmd[cmd[:, 0] > SCANS_STOP_S + GAP_S + 0.5]
    assert np.all(after[:, 1] > 0.0)
    assert live.statuses[-1].state == STATE_OK


def test_replay_through_a_fresh_real_brain_gives_the_live_commands(live, tmp_path):
    out = tmp_path / "replay"
    assert beobot(["replay", str(live.log), "--out", str(out)]
                  + [a for o in OVERLAYS for a in ("--set", o)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["events"] == live.recorder.count
    with open(out / "commands.csv") as f:
        replayed = np.array([(float(r["t"]), float(r["v"]), float(r["omega"]))
                             for r in csv.DictReader(f)])
    live_cmd = _array(live.commands)
    replayed = replayed[replayed[:, 0] <= live_cmd[-1, 0] + 1e-9]
    assert replayed.shape == live_cmd.shape
    np.testing.assert_allclose(replayed, live_cmd, rtol=0, atol=1e-9)
    assert np.count_nonzero(live_cmd[:, 1]) > 0.8 * len(live_cmd)  # not a trivial all-zero run


def test_deploy_cli_with_the_real_brain_writes_a_trace_beobot_timing_reads(tmp_path, capsys):
    """``beobot deploy`` over ``memq://``: a private bus with no drivers on it (memq does not
    cross ``DrakeLcm`` instances), so the watchdog holds every command at zero. The default
    ``driver=manual`` still runs the brain, and ``hardware.*`` settings apply."""
    out = tmp_path / "deploy"
    assert beobot(["deploy", "--lcm-url", "memq://", "--duration", "1", "--out", str(out),
                   "--set", "station.camera.enabled=false",
                   "--set", "hardware.command_period=0.04"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rtf"] == pytest.approx(1.0, abs=0.35)
    assert 20 <= summary["motor_commands_sent"] <= 27  # 25 Hz, not the default 50 Hz
    assert summary["motor_commands_stopped"] == summary["motor_commands_sent"]
    with open(out / "trace.csv") as f:
        modules = {r["module"] for r in csv.DictReader(f)}
    assert {"odometry", "mcl", "goal_manager", "grid_map", "path_planner"} <= modules
    capsys.readouterr()
    assert timing_main([str(out / "trace.csv")]) == 0
    report = capsys.readouterr().out
    planner = [line.split() for line in report.splitlines() if line.split()[:2] == [
        "path_planner", "measured"]]
    assert planner  # the compute-vs-declared table: the brain's latencies were measured
    assert (out / "timeline").is_dir()
