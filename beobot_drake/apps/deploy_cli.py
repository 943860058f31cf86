"""``beobot deploy``, ``driver camera|hokuyo|sim|serial``, ``record``, ``replay``.

``add_subcommands(subparsers, brain_factory)`` registers them on ``beobot``'s
subparsers; each sets ``handler(args) -> exit code``. ``deploy`` and
``replay`` need the brain: ``brain_factory(builder, scenario, world, trace)
-> (inputs, motor_command)`` as documented in ``diagrams/loop.py``.
"""

import argparse
import copy
import csv
import dataclasses
import json
import sys
from collections.abc import Callable

from beobot_drake.config import Scenario
from beobot_drake.diagrams.loop import BrainFactory
from beobot_drake.hardware.hardware_config import HardwareConfig
from beobot_drake.hardware.lcm_bus import open_bus
from beobot_drake.output_dir import COMPLETE_MARKER, StagedOutput
from beobot_drake.scenario_loading import ScenarioError, load_scenario

Handler = Callable[[argparse.Namespace], int]


def add_subcommands(subparsers: argparse._SubParsersAction,
                    brain_factory: BrainFactory | None = None) -> None:
    """Register the hardware subcommands; ``brain_factory`` builds the brain for deploy/replay."""
    dep = subparsers.add_parser("deploy", help="run the brain on the robot over LCM")
    _scenario_args(dep)
    _lcm_arg(dep)
    dep.add_argument("--duration", type=float, default=0.0,
                     help="stop after this many seconds (default: scenario.duration, else Ctrl-C)")
    dep.add_argument("--out", default="out/deploy", help="output directory (default out/deploy)")
    _camera_arg(dep)
    dep.set_defaults(handler=_guarded(lambda a: _deploy(a, brain_factory)))

    drv = subparsers.add_parser("driver", help="bridge one device to LCM")
    kinds = drv.add_subparsers(dest="driver_kind", required=True)
    cam = kinds.add_parser("camera", help="OpenCV camera or video file -> CAMERA")
    cam.add_argument("--device", required=True, help="device index (0) or a video file")
    cam.add_argument("--loop", action="store_true", help="restart a video file at its end")
    cam.add_argument("--frames", type=int, default=0, help="stop after N frames (0: never)")
    hok = kinds.add_parser("hokuyo", help="Hokuyo SCIP 2.0 laser over TCP -> LASER_SCAN "
                           "(--low: the low laser -> LOW_LASER_SCAN)")
    hok.add_argument("--low", action="store_true",
                     help="the low laser (hardware.low_hokuyo, channel low_laser_scan)")
    hok.add_argument("--host", help="laser address (default: hardware.hokuyo.host, "
                     f"{HardwareConfig().hokuyo.host})")
    hok.add_argument("--port", type=int, help="laser TCP port (default: hardware.hokuyo.port, "
                     f"{HardwareConfig().hokuyo.port})")
    hok.add_argument("--mode", choices=("md", "gd"), default="md",
                     help="md: stream scans (default); gd: poll one scan at a time")
    hok.add_argument("--scans", type=int, default=0, help="stop after N scans (0: never)")
    sim = kinds.add_parser("sim", help="the simulated station as a process on LCM")
    sim.add_argument("--duration", type=float, default=0.0, help="sim seconds (0: Ctrl-C)")
    sim.add_argument("--realtime-rate", type=float, default=1.0)
    ser = kinds.add_parser("serial", help="IMU/encoder/motor board on a serial port")
    ser.add_argument("--device", help="serial port (default: hardware.serial.device, "
                     f"{HardwareConfig().serial.device})")
    ser.add_argument("--baud", type=int, help="baud rate (default: hardware.serial.baud, "
                     f"{HardwareConfig().serial.baud})")
    ser.add_argument("--duration", type=float, default=0.0, help="seconds (0: Ctrl-C)")
    for p in (cam, hok, sim, ser):
        _scenario_args(p)
        _lcm_arg(p)
    drv.set_defaults(handler=_guarded(_driver))

    rec = subparsers.add_parser("record", help="write every LCM channel to a log file")
    rec.add_argument("log", help="LCM log file to write")
    _lcm_arg(rec)
    rec.add_argument("--duration", type=float, default=0.0, help="seconds (0: Ctrl-C)")
    rec.add_argument("--overwrite", action="store_true")
    rec.set_defaults(handler=_guarded(_record))

    rep = subparsers.add_parser("replay", help="play an LCM log through the brain offline")
    rep.add_argument("log", help="LCM log file (from beobot record)")
    _scenario_args(rep)
    rep.add_argument("--out", default="out/replay", help="output directory (default out/replay)")
    _camera_arg(rep)
    rep.set_defaults(handler=_guarded(lambda a: _replay(a, brain_factory)))


def _scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", help="scenario YAML (defaults: the paper's values)")
    p.add_argument("--set", dest="overlays", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario value")


def _camera_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--camera", metavar="cam.yaml",
                   help="camera YAML from calibrate-camera: its horizon row is the road "
                        "modules' (default: hardware.camera_calibration)")


def _lcm_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--lcm-url", help="LCM bus (default: hardware.lcm.lcm_url, "
                   f"{HardwareConfig().lcm.lcm_url})")


def _guarded(handler: Handler) -> Handler:
    def run(args: argparse.Namespace) -> int:
        try:
            return handler(args)
        except (ScenarioError, ValueError, OSError, RuntimeError) as err:
            print(f"beobot: error: {err}", file=sys.stderr)
            return 2
    return run


def _setup(args: argparse.Namespace) -> tuple[Scenario, HardwareConfig]:
    """The scenario and its ``hardware`` settings, ``--lcm-url`` and ``--camera`` applied."""
    scenario = load_scenario(getattr(args, "scenario", None), getattr(args, "overlays", []))
    config = scenario.hardware
    if getattr(args, "lcm_url", None):
        lcm = copy.copy(config.lcm)
        lcm.lcm_url = args.lcm_url
        config = dataclasses.replace(config, lcm=lcm)
    if getattr(args, "camera", None):
        config = dataclasses.replace(config, camera_calibration=args.camera)
    return scenario, config


def _given(args: argparse.Namespace, *names: str) -> dict:
    """The options among ``names`` given on the command line (the rest keep the config's)."""
    return {n: getattr(args, n) for n in names if getattr(args, n) is not None}


def _need_brain(brain_factory: BrainFactory | None, command: str) -> BrainFactory:
    if brain_factory is None:
        raise RuntimeError(f"{command}: no brain is registered (add_subcommands was given no "
                           "brain_factory)")
    return brain_factory


def _deploy(args: argparse.Namespace, brain_factory: BrainFactory | None) -> int:
    from beobot_drake.apps.deploy_job import DeployOptions, deploy

    scenario, config = _setup(args)
    summary = deploy(scenario, _need_brain(brain_factory, "deploy"),
                     DeployOptions(out=args.out, duration=args.duration), config)
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0


def _driver(args: argparse.Namespace) -> int:
    scenario, config = _setup(args)
    if args.driver_kind == "sim":
        from beobot_drake.apps.sim_driver import run_sim_driver

        print(json.dumps(run_sim_driver(scenario, config, duration=args.duration,
                                        realtime_rate=args.realtime_rate), sort_keys=True))
        return 0
    bus = open_bus(config.lcm, live=False)  # a driver may write a log: file://...?mode=w
    ch = config.channels
    if args.driver_kind == "camera":
        from beobot_drake.hardware.drivers.camera import CameraDriver

        cam = scenario.station.camera
        n = CameraDriver(args.device, bus, channel=ch.camera, width=cam.width,
                         height=cam.height, rate_hz=1.0 / cam.timing.period,
                         loop=args.loop).run(args.frames)
        print(f"camera driver: published {n} frames on {ch.camera}")
    elif args.driver_kind == "hokuyo":
        from beobot_drake.hardware.drivers.hokuyo import HokuyoDriver

        device, channel = ((config.low_hokuyo, ch.low_laser_scan) if args.low
                           else (config.hokuyo, ch.laser_scan))
        hokuyo = dataclasses.replace(device, **_given(args, "host", "port"))
        drv = HokuyoDriver(hokuyo, bus, channel=channel, mode=args.mode)
        drv.run(args.scans)
        print(f"hokuyo driver: published {drv.published} scans on {channel}, rejected "
              f"{drv.rejected}{': ' + drv.last_error if drv.last_error else ''}")
    else:
        from beobot_drake.hardware.drivers.beobot_board import BeobotBoardProtocol
        from beobot_drake.hardware.drivers.serial_driver import SerialDriver
        from beobot_drake.hardware.drivers.serial_port import open_serial

        serial = dataclasses.replace(config.serial, **_given(args, "device", "baud"))
        fd = open_serial(serial.device, serial.baud)
        drv = SerialDriver(fd, BeobotBoardProtocol(ch), bus,
                           command_timeout=config.motor_command_timeout)
        drv.run(args.duration)
        print(f"serial driver: published {drv.published}, forwarded {drv.commands} commands, "
              f"rejected {drv.rejected}")
    return 0


def _record(args: argparse.Namespace) -> int:
    from beobot_drake.apps.record_replay import record

    _, config = _setup(args)
    n = record(config.lcm, args.log, duration=args.duration, overwrite=args.overwrite)
    print(f"record: {n} messages from {config.lcm.lcm_url} -> {args.log}")
    return 0


def _replay(args: argparse.Namespace, brain_factory: BrainFactory | None) -> int:
    from beobot_drake.apps.deploy_job import station_counts, write_schedule
    from beobot_drake.apps.record_replay import replay_log, replay_warnings
    from beobot_drake.world.loaded_world import load_world

    scenario, config = _setup(args)
    stage = StagedOutput(args.out)  # a bad --out fails now, not after the replay
    report = replay_log(args.log, scenario, load_world(scenario.world.campus),
                        _need_brain(brain_factory, "replay"), config=config)
    summary = {"log": str(args.log), "events": report.events, "replayed": report.replayed,
               "sim_time_s": report.sim_time_s, "wall_time_s": report.wall_time_s,
               "speedup": report.speedup, "motor_commands": len(report.commands),
               "channels": station_counts(report.loop), "out_of_order": report.out_of_order,
               "trailing_bytes": report.trailing_bytes}
    for warning in replay_warnings(args.log, report):
        print(f"beobot replay: warning: {warning}", file=sys.stderr)
    with stage:
        with open(stage.path / "commands.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(("t", "v", "omega"))
            w.writerows((repr(c.stamp), repr(c.v), repr(c.omega)) for c in report.commands)
        report.loop.trace.write_csv(stage.path / "trace.csv")
        write_schedule(report.loop.scenario, stage.path / "schedule.csv")
        (stage.path / COMPLETE_MARKER).write_text(json.dumps(summary, indent=2,
                                                             sort_keys=True) + "\n")
        stage.commit()
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0
