"""``beobot record`` and ``beobot replay`` (DESIGN.md "Hardware deployment").

Record: every message on the bus goes to an LCM log file (``lcm.EventLog``),
stamped by a clock, the wall clock for a live robot.

Replay: the station's input channels of a log (sensors and e-stop) are
published into a private ``memq://`` bus feeding a fresh hardware loop (the
hardware station plus the brain a factory builds), each at its logged time,
as fast as the brain computes. The commands the station publishes are
collected and reported with the timing trace. pydrake binds no log playback
system, hence this loop. Events stamped out of time order are skipped and a
cut-off last event is reported (``log_scan.py``).

Log time -> diagram time uses the ``time_origin_utime`` of the log's first
``STATUS`` heartbeat, so a replay lands on the diagram times of the recorded
run; with no heartbeat, the first event is time 0. A log recorded with
``lockstep.lockstep_clock`` replays exactly: with fixed latencies the brain
sees every message at the same diagram time, so the commands are the same.
A wall-clock log of a real-time run replays each message at its arrival
time, which the live station saw at its next simulator step.
"""

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import lcm
from pydrake.lcm import DrakeLcm, DrakeLcmInterface, DrakeLcmParams
from pydrake.systems.analysis import Simulator

from beobot_drake.config import Scenario
from beobot_drake.diagrams.loop import BrainFactory, Loop, MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.hardware.converters import MessageRejected, decode_motor_command
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.lcm_bus import open_bus
from beobot_drake.hardware.log_scan import scan_log
from beobot_drake.hardware.station_clock import StationClock, wall_utime
from beobot_drake.hardware.status_codec import decode_status
from beobot_drake.messages import MotorCommand
from beobot_drake.world.loaded_world import LoadedWorld


class Recorder:
    """Writes every message on ``bus`` to the LCM log ``path``, stamped by ``clock()`` (us)."""

    def __init__(self, bus: DrakeLcmInterface, path: str | Path, *,
                 clock: Callable[[], int] = wall_utime, overwrite: bool = False) -> None:
        self.path = Path(path)
        self._log = lcm.EventLog(str(self.path), "w", overwrite=overwrite)
        self._clock = clock
        self.count = 0
        # LCM calls the handler from C, where an exception cannot propagate:
        # keep the first one and raise it from ``check``.
        self.error: Exception | None = None
        bus.SubscribeAllChannels(self._on_message)

    def _on_message(self, channel: str, data: bytes) -> None:
        if self.error is not None:
            return
        try:
            self._log.write_event(self._clock(), channel, data)
            self.count += 1
        except Exception as err:  # see __init__: re-raised by check()
            self.error = err

    def check(self) -> None:
        if self.error is not None:
            raise RuntimeError(f"{self.path}: recording failed: {self.error}") from self.error

    def close(self) -> None:
        self._log.close()
        self.check()


def record(bus_params: DrakeLcmParams, path: str | Path, *, duration: float = 0.0,
           overwrite: bool = False) -> int:
    """Record the bus ``bus_params`` for ``duration`` s (0: until Ctrl-C); return the count."""
    bus = open_bus(bus_params)
    rec = Recorder(bus, path, overwrite=overwrite)
    end = time.monotonic() + duration if duration > 0 else float("inf")
    try:
        while time.monotonic() < end:
            bus.HandleSubscriptions(100)
            rec.check()
    except KeyboardInterrupt:
        pass
    finally:
        rec.close()
    return rec.count


@dataclass
class ReplayReport:
    """What a replay did: the commands it produced and how fast it ran."""

    loop: Loop
    events: int
    replayed: int
    sim_time_s: float
    wall_time_s: float
    # (diagram time, v, omega) of every MOTOR_COMMAND the station published.
    commands: list[MotorCommand]
    # Events skipped as stamped out of time order, and the bytes of a cut-off
    # last event (hardware/log_scan.py).
    out_of_order: int = 0
    trailing_bytes: int = 0

    @property
    def speedup(self) -> float:
        return self.sim_time_s / max(self.wall_time_s, 1e-9)


def log_origin_utime(path: str | Path, status_channel: str) -> int:
    """The recorded run's ``time_origin_utime`` (first heartbeat), else the first event's time."""
    first = None
    for event in _events(path):
        if first is None:
            first = event.timestamp
        if event.channel == status_channel:
            try:
                return decode_status(event.data, status_channel, StationClock())[1]
            except MessageRejected:
                continue
    if first is None:
        raise ValueError(f"{path}: the log holds no events")
    return first


def replay_log(path: str | Path, scenario: Scenario, world: LoadedWorld,
               brain_factory: BrainFactory, *, config: HardwareConfig | None = None,
               settle: float = 0.1) -> ReplayReport:
    """Play the log's station inputs through a fresh hardware loop; ``settle`` s run on after.

    ``config`` (channel names, watchdog) defaults to the scenario's ``hardware`` settings.
    """
    config = config or scenario.hardware
    ch = config.channels
    clock = StationClock(log_origin_utime(path, ch.status))
    scan = scan_log(path)
    bus = DrakeLcm("memq://")
    station = MakeStation(scenario, hardware=True, lcm=bus, hardware_config=config, clock=clock)
    loop = MakeLoop(station, brain_factory, scenario=scenario, world=world)
    commands: list[MotorCommand] = []
    bus.Subscribe(ch.motor_command, lambda data: commands.append(
        decode_motor_command(data, ch.motor_command, clock)[0]))
    inputs = {ch.camera, ch.laser_scan, ch.low_laser_scan, ch.imu, ch.wheel_encoders, ch.estop}
    sim = Simulator(loop.diagram)
    sim.set_target_realtime_rate(0.0)
    sim.Initialize()
    start = time.perf_counter()
    events = replayed = 0
    for event, in_order in zip(_events(path), scan.in_order, strict=True):
        events += 1
        if not in_order or event.channel not in inputs:
            continue
        t = clock.to_time(event.timestamp)
        if t > sim.get_context().get_time():
            sim.AdvanceTo(t)
        bus.Publish(event.channel, event.data)
        replayed += 1
    sim.AdvanceTo(sim.get_context().get_time() + settle)
    wall = time.perf_counter() - start
    return ReplayReport(loop, events, replayed, sim.get_context().get_time(), wall, commands,
                        scan.out_of_order, scan.trailing_bytes)


def replay_warnings(path: str | Path, report: ReplayReport) -> list[str]:
    """What the operator must know about the log ``report`` replayed, one line each."""
    out = []
    if report.trailing_bytes:
        out.append(f"{path}: the log ends mid-event ({report.trailing_bytes} bytes after the "
                   f"last whole event): the recording was cut; replayed its {report.events} "
                   "whole events")
    if report.out_of_order:
        out.append(f"{path}: skipped {report.out_of_order} of {report.events} events stamped "
                   "out of time order")
    return out


def _events(path: str | Path) -> Iterator[lcm.Event]:
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: no such LCM log")
    log = lcm.EventLog(str(path), "r")
    try:
        yield from log
    finally:
        log.close()
