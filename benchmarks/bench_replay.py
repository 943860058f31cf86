"""``beobot replay`` speed: simulated seconds of a recorded robot log per wall second.

A replay plays a log's sensor messages through a fresh hardware loop with the
navigation brain, as fast as it can (``apps/record_replay.py``). The log
is recorded here first: the sim station as an LCM driver in lockstep with the
hardware loop, on one ``memq://`` bus, camera off (as in
tests/test_hardware_loop.py and tests/test_hardware_brain.py, whose
``speedup > 2`` assertions this replaces). Target: speedup > 2, so that a log
replays in under half its length.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator

from beobot_drake.apps.record_replay import Recorder, replay_log
from beobot_drake.apps.simulate_job import make_simulator
from beobot_drake.apps.training_job import AddTrainedBrainToBuilder
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.sim_lcm_driver import MakeSimDriver
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.lockstep import advance_lockstep, lockstep_clock
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import load_world

TARGET_SPEEDUP = 2.0
OVERLAYS = ["driver=autonomous", "station.camera.enabled=false", "route=ATHL", "crowd=low",
            "random_seed=2"]


def _record(log: Path, sim_seconds: float) -> None:
    scenario = load_scenario(None, OVERLAYS)
    world = load_world(scenario.world.campus)
    bus = DrakeLcm("memq://")
    driver = MakeSimDriver(scenario, world, bus)
    station = MakeStation(scenario, hardware=True, lcm=bus)
    loop = MakeLoop(station, AddTrainedBrainToBuilder, scenario=scenario, world=world)
    hw = Simulator(loop.diagram)
    recorder = Recorder(bus, log, clock=lockstep_clock(hw, loop.station.clock))
    hw.Initialize()
    advance_lockstep([hw, make_simulator(driver, scenario)], sim_seconds, step_us=1000)
    recorder.close()


def run(sim_seconds: float = 10.0) -> dict:
    scenario = load_scenario(None, OVERLAYS)
    world = load_world(scenario.world.campus)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "live.lcmlog"
        _record(log, sim_seconds)
        report = replay_log(log, scenario, world, AddTrainedBrainToBuilder)
    return {"replay_sim_s": report.sim_time_s, "replay_wall_s": report.wall_time_s,
            "replay_speedup": report.speedup, "replay_motor_commands": len(report.commands),
            "replay_target_speedup": TARGET_SPEEDUP}


if __name__ == "__main__":
    print(run())
