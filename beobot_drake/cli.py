"""``beobot``: simulate, show the schedule, analyze timing.

Subcommands:
- ``simulate``: the multi-rate diagram closed loop on the built-in campus;
- ``schedule``: the static schedule of a scenario as a table;
- ``timing``: data age, end-to-end chains and timeline charts from a trace;
- ``train``: the training drive that builds the vision artifacts (§4.1);
- ``evaluate``, ``sweep``: experiments on an executor (README "Experiments", §4);
- ``soak``: full-route laps to a distance, the crowd stress (README "Long runs");
- ``deploy``, ``driver``, ``record``, ``replay``: hardware over LCM (README
  "Deploy on a robot").
"""

import argparse
import json
import sys

from beobot_drake.config import DRIVERS, Scenario
from beobot_drake.meshcat_server import DEFAULT_HOST
from beobot_drake.scenario_loading import ScenarioError, load_scenario
from beobot_drake.termination import Terminated, signal_exit, stop_signals_unwind
from beobot_drake.world.world_config import CROWDS


def _add_scenario_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--scenario", help="scenario YAML (defaults: the paper's values)")
    p.add_argument("--set", dest="overlays", action="append", default=[], metavar="KEY=VALUE",
                   help="override one scenario value, e.g. --set station.lrf.timing.period=0.1")


def _scenario_from(args: argparse.Namespace) -> Scenario:
    overlays = list(args.overlays)
    for key in ("route", "crowd", "driver", "duration", "seed", "oracle"):
        value = getattr(args, key, None)
        if value is None:
            continue
        if key == "seed":
            overlays.append(f"random_seed={value}")
        elif key == "oracle":
            overlays.append(f"oracles=[{value}]")
        else:
            overlays.append(f"{key}={value}")
    scenario = load_scenario(args.scenario, overlays)
    scenario.faults += getattr(args, "fault", None) or []  # issue 14: beobot_drake/faults/
    return scenario


def _window(text: str) -> tuple[float, float]:
    """``T0:T1`` sim seconds with 0 <= T0 <= T1."""
    try:
        t0, t1 = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--frames {text!r}: expected T0:T1 in sim seconds, "
                                         "e.g. 10:20") from None
    if not 0.0 <= t0 <= t1:
        raise argparse.ArgumentTypeError(f"--frames {text!r}: need 0 <= T0 <= T1")
    return t0, t1


def _exports(text: str) -> tuple[str, ...]:
    """``tum,mcap``: validated export names."""
    from beobot_drake.apps.export_job import parse_exports

    try:
        return parse_exports(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="beobot", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="simulate a route closed loop")
    _add_scenario_args(sim)
    sim.add_argument("--route", help="LIBR, PROF or ATHL (default ATHL)")
    sim.add_argument("--crowd", choices=CROWDS)
    sim.add_argument("--driver", choices=DRIVERS)
    sim.add_argument("--duration", type=float, help="stop after this many sim seconds")
    sim.add_argument("--seed", type=int)
    sim.add_argument("--oracle", help="comma-separated oracle modes (road,location)")
    sim.add_argument("--fault", action="append", metavar="SPEC",
                     help="inject a fault, KIND:MODE[=VALUE]@START[+DURATION] (repeatable), "
                          "e.g. camera:black@120+30, lrf:lost@60, imu:bias=30@60, "
                          "encoders:slip@30+20, landmark_matcher:overrun@60+20, "
                          "kidnap:move=20@90 (README \"Faults\")")
    sim.add_argument("--out", default="out", help="output directory (default out/)")
    sim.add_argument("--json", action="store_true", help="print the summary as JSON last")
    sim.add_argument("--meshcat", action="store_true",
                     help="live Meshcat view, on localhost unless --meshcat-host says otherwise")
    sim.add_argument("--meshcat-host", default=DEFAULT_HOST, metavar="HOST",
                     help="address the Meshcat server (--meshcat, --record) listens on "
                          "(default localhost; 0.0.0.0 or * for every interface: anyone who "
                          "can reach this machine can then watch and change the scene)")
    sim.add_argument("--record", metavar="HTML", help="write a static Meshcat HTML replay")
    sim.add_argument("--no-progress", action="store_true", help="no progress bar")
    sim.add_argument("--frames", metavar="T0:T1", type=_window,
                     help="write dashboard and local-map PNGs (Figs. 11, 13, 16) of sim "
                          "seconds T0..T1 to OUT/frames/ (autonomous driver)")
    sim.add_argument("--export", metavar="LIST", type=_exports, default=(),
                     help="comma list of tum (OUT/trajectory_truth.tum, "
                          "trajectory_estimate.tum) and mcap (OUT/rosbag/, a ROS 2 bag)")
    sim.add_argument("--video", action="store_true",
                     help="OUT/dashboard.mp4 of the Fig. 16 dashboard, 2 frames per sim "
                          "second: of the --frames window if given, else of the whole run "
                          "(autonomous driver; about 0.5-1 s of drawing per frame)")
    sim.add_argument("--graphviz", metavar="FILE",
                     help="write the closed-loop diagram (station, brain or driver) as "
                          "Graphviz DOT to FILE once it is built, then run as usual; "
                          "render it with e.g. dot -Tsvg FILE")

    sch = sub.add_parser("schedule", help="print the static schedule")
    _add_scenario_args(sch)
    sch.add_argument("--driver", choices=DRIVERS)

    tim = sub.add_parser("timing", help="analyze a timing trace", add_help=False)
    tim.add_argument("rest", nargs=argparse.REMAINDER)

    tr = sub.add_parser("train", help="training drive: segment classifier + landmark database")
    _add_scenario_args(tr)
    tr.add_argument("--route", default="ALL", help="LIBR, PROF, ATHL or ALL (default)")
    tr.add_argument("--force", action="store_true", help="retrain even if cached")

    _add_experiment_parsers(sub)
    _add_soak_parser(sub)
    _add_road_parsers(sub)

    from beobot_drake.apps.deploy_cli import add_subcommands
    from beobot_drake.apps.training_job import AddTrainedBrainToBuilder

    add_subcommands(sub, AddTrainedBrainToBuilder)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``beobot`` command ``argv`` (default: ``sys.argv[1:]``); return its exit code.

    SIGTERM and SIGINT unwind (a run's staging directory is removed) and end in
    one line and exit code 128 + the signal's number.
    """
    argv = sys.argv[1:] if argv is None else argv
    with stop_signals_unwind():
        try:
            return _command(argv)
        except (Terminated, KeyboardInterrupt) as err:
            message, code = signal_exit(err)
            print(f"beobot: {message}", file=sys.stderr)
            return code


def _command(argv: list[str]) -> int:
    if argv[:1] == ["timing"]:
        from beobot_drake.analysis.timing_report import timing_main

        return timing_main(argv[1:])
    args = _build_parser().parse_args(argv)
    if getattr(args, "handler", None) is not None:
        return args.handler(args)
    try:
        if args.command == "train":
            return _train(args)
        scenario = _scenario_from(args)
        if args.command == "schedule":
            from beobot_drake.diagrams.module_registry import scenario_schedule
            from beobot_drake.schedule import format_schedule

            print(format_schedule(list(scenario_schedule(scenario).values())))
            return 0
        from beobot_drake.apps.simulate_job import SimulateOptions, simulate

        summary = simulate(scenario, SimulateOptions(
            out=args.out, meshcat=args.meshcat, meshcat_host=args.meshcat_host,
            record=args.record,
            progress=not args.no_progress, frames=args.frames, exports=args.export,
            video=args.video, graphviz=args.graphviz))
    except (ScenarioError, ValueError) as err:
        print(f"beobot: error: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary, sort_keys=True))
    return 0


def _add_experiment_parsers(sub) -> None:
    """``evaluate`` (the §4 protocol) and ``sweep`` (a --set grid); README "Experiments"."""

    def executor_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--out", required=True, help="output folder (runs cached in OUT/runs/)")
        p.add_argument("--executor", default="local", choices=("local", "dask"),
                       help="local process pool (default) or Dask distributed")
        p.add_argument("--workers", type=int, help="worker processes (default: the cores)")
        p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                       help="submit to this Dask scheduler instead of a LocalCluster")
        p.add_argument("--no-progress", action="store_true", help="no progress bar")

    ev = sub.add_parser("evaluate", help="run the paper's evaluation protocol (§4), write a report")
    _add_scenario_args(ev)
    ev.add_argument("--protocol", default="paper", help="paper (full routes) or quick (60 s)")
    ev.add_argument("--seeds", type=int, default=3, help="seeds 1..N (default 3)")
    ev.add_argument("--drivers", help="comma list of autonomous,manual (default both)")
    executor_args(ev)
    ev.set_defaults(handler=_experiment("evaluate"))

    sw = sub.add_parser("sweep", help="run a grid of --set key=v1,v2,... values, write sweep.md")
    _add_scenario_args(sw)
    sw.add_argument("--seeds", type=int, default=3, help="seeds 1..N (default 3)")
    sw.add_argument("--route", default="ATHL", help="LIBR, PROF or ATHL (default ATHL)")
    sw.add_argument("--duration", type=float, required=True, help="sim seconds per run")
    sw.add_argument("--driver", default="autonomous", choices=DRIVERS)
    sw.add_argument("--crowd", default="low", choices=CROWDS)
    executor_args(sw)
    sw.set_defaults(handler=_experiment("sweep"))


def _add_soak_parser(sub) -> None:
    """``soak``: full-route laps to a distance, and the crowd stress (issue 14 §5)."""
    p = sub.add_parser("soak", help="full-route laps cycling LIBR, PROF, ATHL to a distance")
    _add_scenario_args(p)
    p.add_argument("--distance", type=float, default=10_000.0,
                   help="metres of route to cover (default 10000, the paper's 10.11 km)")
    p.add_argument("--crowd-factor", type=float, metavar="F",
                   help="crowd stress: the high crowd at F x Table I density on every lap")
    p.add_argument("--out", default="out/soak", help="output folder (default out/soak)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(handler=_soak)


def _soak(args: argparse.Namespace) -> int:
    from beobot_drake.apps.soak_app import soak_main

    try:
        return soak_main(args)
    except (ScenarioError, ValueError) as err:
        print(f"beobot soak: error: {err}", file=sys.stderr)
        return 2


def _add_road_parsers(sub) -> None:
    """``road`` and ``calibrate-camera``: road recognition on real footage (§3.2.1)."""

    def footage_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("source", nargs="?", help="a video file or a folder of images")
        p.add_argument("--device", type=int, help="a camera device index instead of a file")
        p.add_argument("--fps", type=float,
                       help="frame rate for stamps (default: the video's, else 30)")
        p.add_argument("--max-frames", type=int, default=0, help="stop after N frames")
        _add_scenario_args(p)

    rd = sub.add_parser("road", help="road recognition on a video, image folder or camera")
    footage_args(rd)
    rd.add_argument("--out", default="out/road", help="output folder (default out/road)")
    rd.add_argument("--camera", metavar="FILE.yaml",
                    help="camera YAML (intrinsics, pitch or horizon row), e.g. from "
                         "calibrate-camera")
    rd.add_argument("--no-video", action="store_true", help="do not write road.mp4")
    rd.set_defaults(handler=_road_command("road"))

    cal = sub.add_parser("calibrate-camera",
                         help="horizon row and camera pitch from a clip of straight road")
    footage_args(cal)
    cal.add_argument("--out", default="cam.yaml", help="camera YAML to write (cam.yaml)")
    cal.add_argument("--camera", metavar="intrinsics.yaml",
                     help="camera YAML with the intrinsics (default: a 60 deg lens)")
    cal.set_defaults(handler=_road_command("calibrate-camera"))


def _road_command(command: str):
    def handler(args: argparse.Namespace) -> int:
        if (args.source is None) == (args.device is None):
            print(f"beobot {command}: error: give VIDEO_OR_FOLDER or --device N",
                  file=sys.stderr)
            return 2
        try:
            if command == "road":
                from beobot_drake.apps.road_app import road_main

                return road_main(args)
            from beobot_drake.apps.calibrate_app import calibrate_main

            return calibrate_main(args)
        except (ScenarioError, ValueError) as err:
            print(f"beobot {command}: error: {err}", file=sys.stderr)
            return 2
    return handler


def _experiment(command: str):
    def handler(args: argparse.Namespace) -> int:
        from beobot_drake.apps.evaluate_app import evaluate_main
        from beobot_drake.apps.sweep_app import sweep_main

        try:
            return (evaluate_main if command == "evaluate" else sweep_main)(args)
        except (ScenarioError, ValueError) as err:
            print(f"beobot {command}: error: {err}", file=sys.stderr)
            return 2
    return handler


def _train(args: argparse.Namespace) -> int:
    from beobot_drake.apps.training_job import ensure_artifacts, train_artifacts
    from beobot_drake.world.loaded_world import load_world

    overlays = list(args.overlays)
    if args.route != "ALL":
        overlays.append(f"localization.training.routes=[{args.route}]")
    scenario = load_scenario(args.scenario, overlays)
    world = load_world(scenario.world.campus)
    build = train_artifacts if args.force else ensure_artifacts
    art = build(scenario, world)
    print(f"{'artifacts':>12}: {art.directory}")
    print(f"{'segments':>12}: {len(art.classifier.segment_ids)}")
    print(f"{'landmarks':>12}: {len(art.landmarks)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
