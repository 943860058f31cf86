"""``beobot deploy``: the brain on the hardware station, in real time, traced.

DESIGN.md "Hardware deployment": the hardware loop (``diagrams/loop.py``)
runs in a ``Simulator`` with ``target_realtime_rate = 1``; every brain
module's latency model is switched to ``measured`` (the wall time it really
took, released on its release tick), the station's sensor timings are left
alone (on hardware they only set the watchdog's periods). The timing trace and
the schedule are written as ``beobot simulate`` writes them, so ``beobot
timing OUT/trace.csv`` works on a hardware run; ``summary.json`` goes last.
"""

import copy
import csv
import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path

from pydrake.systems.analysis import Simulator

from beobot_drake.config import Scenario
from beobot_drake.diagrams.loop import BrainFactory, Loop, MakeLoop
from beobot_drake.diagrams.module_registry import scenario_schedule
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.converters import MessageRejected, decode_motor_command
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.lcm_bus import open_bus
from beobot_drake.hardware.station_clock import StationClock
from beobot_drake.output_dir import COMPLETE_MARKER, StagedOutput
from beobot_drake.schedule import SCHEDULE_COLUMNS, schedule_rows
from beobot_drake.timing_config import Timing
from beobot_drake.world.loaded_world import load_world

CHUNK_S = 0.5


@dataclass(frozen=True)
class DeployOptions:
    out: str = "out/deploy"
    # Sim seconds to run; 0 takes scenario.duration, and 0 there runs until Ctrl-C.
    duration: float = 0.0
    realtime_rate: float = 1.0


def with_measured_latencies(scenario: Scenario) -> Scenario:
    """A copy of ``scenario`` whose brain timings (all but ``station.*``) are ``measured``."""
    out = copy.deepcopy(scenario)

    def visit(obj: object) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if isinstance(value, Timing):
                value.latency.kind = "measured"
            elif dataclasses.is_dataclass(value) and value is not out.station:
                visit(value)

    visit(out)
    return out


def write_schedule(scenario: Scenario, path: Path) -> None:
    """The scenario's static schedule as schedule.csv (``beobot timing`` reads it)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SCHEDULE_COLUMNS)
        w.writerows(schedule_rows(list(scenario_schedule(scenario).values())))


def station_counts(loop: Loop) -> dict[str, dict[str, int]]:
    """Per channel: messages received, rejected, dropped (JSON-ready)."""
    return {inbox.channel: {"received": inbox.latest.received,
                            "rejected": inbox.latest.rejected,
                            "dropped": inbox.latest.dropped}
            for inbox in loop.station.inboxes.values()}


def deploy(scenario: Scenario, brain_factory: BrainFactory, options: DeployOptions,
           config: HardwareConfig | None = None) -> dict:
    """Run the brain on the hardware station on the bus ``config.lcm``; return the summary.

    ``config`` defaults to the scenario's ``hardware`` settings.
    """
    config = config or scenario.hardware
    bus = open_bus(config.lcm)
    stage = StagedOutput(options.out)  # a bad --out fails now, not after the run
    scenario = with_measured_latencies(scenario)
    world = load_world(scenario.world.campus)
    clock = StationClock()
    station = MakeStation(scenario, hardware=True, lcm=bus, hardware_config=config, clock=clock)
    loop = MakeLoop(station, brain_factory, scenario=scenario, world=world)
    sent = {"commands": 0, "stopped": 0}

    def tally(data: bytes) -> None:
        # LCM calls this from C: a foreign, malformed message must not raise.
        try:
            cmd, _ = decode_motor_command(data, config.channels.motor_command, clock)
        except MessageRejected:
            return
        sent["commands"] += 1
        sent["stopped"] += cmd.v == 0.0 and cmd.omega == 0.0

    bus.Subscribe(config.channels.motor_command, tally)
    sim = Simulator(loop.diagram)
    sim.set_target_realtime_rate(options.realtime_rate)
    stop = options.duration or scenario.duration or float("inf")
    with stage:
        clock.start_now()
        sim.Initialize()
        start = time.perf_counter()
        reason = "duration"
        t = 0.0
        try:
            while t < stop:
                t = min(t + CHUNK_S, stop)
                sim.AdvanceTo(t)
        except KeyboardInterrupt:
            reason = "interrupted"
            t = sim.get_context().get_time()
        wall = time.perf_counter() - start
        summary = {"lcm_url": config.lcm.lcm_url, "sim_time_s": t, "wall_time_s": wall,
                   "rtf": t / max(wall, 1e-9), "stop_reason": reason,
                   "time_origin_utime": clock.origin_utime,
                   "motor_commands_sent": sent["commands"],
                   "motor_commands_stopped": sent["stopped"],
                   "channels": station_counts(loop)}
        loop.trace.write_csv(stage.path / "trace.csv")
        write_schedule(loop.scenario, stage.path / "schedule.csv")
        (stage.path / COMPLETE_MARKER).write_text(json.dumps(summary, indent=2, sort_keys=True)
                                                  + "\n")
        stage.commit()
    return summary
