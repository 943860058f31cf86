"""``beobot simulate``: run a route closed loop, with progress, and write results.

Builds the closed loop (diagrams/loop.py), drives it in chunks so a
progress bar can show sim time, distance, real-time factor and ETA, stops at
the finish, at ``duration`` or at the timeout, then writes the trace, the
schedule, the plots and ``summary.json`` (last) through a staged output
directory.

Faults (``scenario.faults``, ``--fault``; issue 14): the sensor faults are the
sim station's (``diagrams/station_safety.py``); a module overrun scales the
named TimedModule's latency; a kidnap moves the robot between two chunks. A
run whose watchdog has held the robot stopped for ``SAFE_STOP_HOLD_S`` with no
fault due to end ends there, ``stop_reason`` naming the lost sensor and its
fault (or why the station lacks it). The summary lists each fault: when it was
noticed, the time in each watchdog state and the outcome.
"""

import contextlib
import csv
import dataclasses
import json
import math
import resource
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Diagram, System
from tqdm import tqdm

from beobot_drake.analysis.brain_summary import brain_summary
from beobot_drake.analysis.evaluation_samples import evaluation_extras
from beobot_drake.analysis.localization_metrics import write_landmark_matches
from beobot_drake.analysis.run_metrics import motion_metrics
from beobot_drake.analysis.timeline_chart import draw_timelines
from beobot_drake.analysis.trace_io import load_trace
from beobot_drake.analysis.trajectory_plot import plot_trajectory
from beobot_drake.apps.export_job import (
    dashboard_window,
    export_files,
    frames_dir,
    needs_streams,
    write_exports,
)
from beobot_drake.apps.training_job import ensure_artifacts
from beobot_drake.config import Scenario
from beobot_drake.diagrams.loop import Loop, MakeLoop
from beobot_drake.diagrams.module_registry import scenario_specs
from beobot_drake.diagrams.robot import set_start_pose
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.faults.fault_report import (
    SafetyRow,
    fault_report,
    state_durations,
    stop_reason,
)
from beobot_drake.faults.fault_spec import FaultSpec, FaultSpecError, parse_faults
from beobot_drake.faults.kidnap import kidnap_pose
from beobot_drake.hardware.safety_messages import STATE_STALE
from beobot_drake.meshcat_server import DEFAULT_HOST, start_meshcat
from beobot_drake.output_dir import COMPLETE_MARKER, StagedOutput
from beobot_drake.schedule import SCHEDULE_COLUMNS, schedule_rows
from beobot_drake.systems.compute_pool import ComputePool
from beobot_drake.systems.timed import TimedModule, attach_pool
from beobot_drake.termination import raise_if_stopped
from beobot_drake.timing_trace import TimingTrace
from beobot_drake.world.loaded_world import load_world

CHUNK_S = 0.5
# A safety stop held this long (sim s), with no fault due to end, ends the run.
SAFE_STOP_HOLD_S = 5.0
STOPPED_MPS = 0.02
TIMELINE_WINDOW_S = 3.0


@dataclass(frozen=True)
class SimulateOptions:
    out: str = "out"
    meshcat: bool = False
    # The address the Meshcat server (--meshcat, --record) listens on.
    meshcat_host: str = DEFAULT_HOST
    record: str | None = None
    progress: bool = True
    # (t0, t1): write dashboard and local-map frames of that window to out/frames/.
    frames: tuple[float, float] | None = None
    # export_job.EXPORTS to write after the run ("tum", "mcap"), and the dashboard video.
    exports: tuple[str, ...] = ()
    video: bool = False
    # Write the closed loop's Graphviz (DOT) text here before running (Fig. 2's structure).
    graphviz: str | None = None


def _stop_time(scenario: Scenario, route_length: float) -> float:
    if scenario.duration > 0:
        return scenario.duration
    remaining = route_length - scenario.start_offset_m
    return remaining / scenario.station.drive.top_speed_full * scenario.timeout_factor


def start_pose(loop: Loop, scenario: Scenario) -> tuple[float, float, float]:
    """(x, y, yaw) on the route centre ``start_offset_m`` along the route."""
    if scenario.start_offset_m >= loop.route.length:
        raise ValueError(f"start_offset_m = {scenario.start_offset_m!r}: beyond the end of "
                         f"route {scenario.route} ({loop.route.length:.2f} m)")
    xy, heading = loop.route.point_at(scenario.start_offset_m)
    return float(xy[0]), float(xy[1]), float(heading)


def make_simulator(loop: Loop, scenario: Scenario) -> Simulator:
    sim = Simulator(loop.diagram)
    ApplySimulatorConfig(scenario.sim.simulator, sim)
    plant = loop.station.handles.body.GetParentPlant()
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    set_start_pose(plant, ctx, *start_pose(loop, scenario))
    sim.Initialize()
    return sim


def _speed(loop: Loop, root_context) -> float:
    gt = loop.station_system.GetOutputPort("ground_truth").Eval(
        loop.station_system.GetMyContextFromRoot(root_context))
    return gt.v


def leaf_systems(system: System) -> list[System]:
    """Every leaf system inside ``system`` (itself if it is a leaf)."""
    if not isinstance(system, Diagram):
        return [system]
    return [leaf for child in system.GetSystems() for leaf in leaf_systems(child)]


def _cpu_s() -> float:
    """CPU seconds of this process so far, every thread (user + system)."""
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return ru.ru_utime + ru.ru_stime


def run_loop(loop: Loop, scenario: Scenario, progress: bool) -> dict:
    """Advance until finish/duration/timeout; returns timing facts of the run.

    With ``sim.executor: parallel`` the modules whose latency allows it compute
    on a ``ComputePool`` (DESIGN.md "Parallel execution"); the pool and any
    worker process end with the run, also on an error or Ctrl-C.
    """
    with contextlib.ExitStack() as stack:
        stack.callback(loop.station.close)
        pool = None
        if scenario.sim.executor == "parallel":
            pool = stack.enter_context(ComputePool(
                scenario.sim.compute_threads, min_latency=scenario.sim.parallel_min_latency))
        leaves = leaf_systems(loop.diagram)
        parallel = attach_pool(leaves, pool)
        try:
            facts = _advance(loop, scenario, progress)
        finally:
            attach_pool(leaves, None)
        facts["executor"] = scenario.sim.executor
        facts["parallel_modules"] = parallel
        facts["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        facts["worker_peak_rss_mb"] = loop.station.worker_peak_rss_mb()
        return facts


def _advance(loop: Loop, scenario: Scenario, progress: bool) -> dict:
    loop.station.start_workers()  # their set-up overlaps the simulator's
    sim = make_simulator(loop, scenario)
    loop.station.wait_ready()  # the render worker's set-up is not the run's
    root = sim.get_context()
    stop = _stop_time(scenario, loop.route.length)
    bar = tqdm(total=round(loop.route.length, 1), unit="m", disable=not progress,
               desc=f"{scenario.route} {scenario.crowd} crowd", dynamic_ncols=True,
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} m "
                          "[{elapsed}<{remaining}{postfix}]")
    start, cpu0, worker_cpu0 = time.perf_counter(), _cpu_s(), loop.station.worker_cpu_s()
    reason = "duration" if scenario.duration > 0 else "timeout"
    faults = loop.station.safety.faults if loop.station.safety is not None else ()
    kidnaps = [f for f in faults if f.kind == "kidnap"]
    t, stopped_since = 0.0, math.inf
    try:
        while t < stop - 1e-9:
            t = min([t + CHUNK_S, stop, *(k.start for k in kidnaps if k.start > t + 1e-9)])
            sim.AdvanceTo(t)
            raise_if_stopped()  # a signal swallowed inside a Drake callback
            for k in kidnaps:
                if abs(k.start - t) <= 1e-9:
                    _kidnap(loop, sim, k)
            held = _safety_stop(loop, root, t)
            stopped_since = min(stopped_since, t) if held else math.inf
            if held and _ends_in_stop(faults, t, t - stopped_since, _speed(loop, root)):
                reason = held
                break
            s, finished = loop.progress(root)
            wall = time.perf_counter() - start
            bar.n = round(min(s, loop.route.length), 1)
            bar.set_postfix_str(f"sim {t:.1f}s, RTF {t / max(wall, 1e-9):.2f}", refresh=False)
            bar.refresh()
            if finished and abs(_speed(loop, root)) < STOPPED_MPS:
                reason = "finished"
                bar.n = bar.total
                bar.refresh()
                break
    finally:
        bar.close()
    if reason in ("duration", "timeout"):
        reason = _safety_stop(loop, root, t) or reason  # held stopped at the end
    # The computes still in flight at the stop: what they publish belongs in the trace.
    for system in leaf_systems(loop.diagram):
        if isinstance(system, TimedModule):
            system.settle(system.GetMyContextFromRoot(root))
    wall, main_cpu = time.perf_counter() - start, _cpu_s() - cpu0
    cpu = main_cpu + loop.station.worker_cpu_s() - worker_cpu0
    return {"sim_time_s": t, "wall_time_s": wall, "rtf": t / max(wall, 1e-9),
            "cpu_s": cpu, "main_cpu_s": main_cpu, "cpu_s_per_sim_s": cpu / max(t, 1e-9),
            "stop_reason": reason}


def _kidnap(loop: Loop, sim: Simulator, fault: FaultSpec) -> None:
    """Carry the robot ``fault.value`` m along the route, at rest (``faults/kidnap.py``)."""
    plant = loop.station.handles.body.GetParentPlant()
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    gt = loop.station_system.GetOutputPort("ground_truth").Eval(
        loop.station_system.GetMyContextFromRoot(sim.get_context()))
    set_start_pose(plant, ctx, *kidnap_pose(loop.route, gt.x, gt.y, gt.yaw, fault.value))


def _safety_stop(loop: Loop, root, t: float) -> str:
    """``safe_stop: ...`` while the station's watchdog holds the robot stopped, else ""."""
    safety = loop.station.safety
    if safety is None:
        return ""
    status = loop.station_system.GetOutputPort("safety_status").Eval(
        loop.station_system.GetMyContextFromRoot(root))
    if status.state != STATE_STALE:
        return ""
    return stop_reason(SafetyRow(t, status.state, status.stale, (), status.last_error),
                       safety.faults, safety.missing)


def _ends_in_stop(faults: tuple[FaultSpec, ...], t: float, held_s: float,
                  speed: float) -> bool:
    """A safety stop ends the run: held ``SAFE_STOP_HOLD_S``, at rest, no sensor fault that
    ended less than ``SAFE_STOP_HOLD_S`` ago or is due to end (it may give the sensor back)."""
    pending = any(f.port and math.isfinite(f.end) and f.end + SAFE_STOP_HOLD_S > t
                  for f in faults)
    return held_s >= SAFE_STOP_HOLD_S and abs(speed) < STOPPED_MPS and not pending


def check_faults(scenario: Scenario) -> tuple[FaultSpec, ...]:
    """The scenario's faults, parsed; an overrun must name a module this run has."""
    faults = parse_faults(scenario.faults)
    modules = [m.name for m in scenario_specs(scenario)]
    for f in faults:
        if f.mode == "overrun" and f.kind not in modules:
            raise FaultSpecError(f"--fault {f.spec!r}: no module {f.kind!r} in this run; "
                                 f"modules: {', '.join(modules)}")
    return faults


def _apply_overruns(loop: Loop, faults: tuple[FaultSpec, ...]) -> None:
    for system in leaf_systems(loop.diagram):
        if isinstance(system, TimedModule):
            system.set_overruns(tuple((f.start, f.end, f.value) for f in faults
                                      if f.mode == "overrun" and f.kind == system.get_name()))


def _write_schedule(loop: Loop, path: Path) -> None:
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(SCHEDULE_COLUMNS)
        w.writerows(schedule_rows(loop.schedule))


def needs_artifacts(scenario: Scenario) -> bool:
    """Vision localization runs (and needs the trained artifacts) in this scenario."""
    return any(m.name == "segment_classifier" for m in scenario_specs(scenario))


def _summary(loop: Loop, scenario: Scenario, facts: dict) -> dict:
    log = loop.station.ground_truth_log.array()
    m = motion_metrics(log, loop.route, facts["sim_time_s"])
    clog = loop.station.collision_log
    brain = {}
    if loop.brain_log is not None:
        brain = brain_summary(loop.brain_log.rows, log, load_world(scenario.world.campus).topo,
                              loop.route, loop.brain_log.matches)
    rows = loop.brain_log.rows if loop.brain_log is not None else []
    extras = evaluation_extras(log, loop.route, _crowd_log(loop), rows)
    return _base_summary(loop, scenario, facts, m, clog) | brain | extras | _safety_summary(
        loop, log, rows, facts["sim_time_s"])


def _safety_summary(loop: Loop, gt: np.ndarray, brain_rows: list[tuple],
                    t_end: float) -> dict:
    """Per fault: noticed when and how, watchdog states, outcome; the run's watchdog states
    and the data each channel's gate dropped as implausible (issue 14)."""
    safety = loop.station.safety
    if safety is None or safety.log is None:
        return {}
    rows = safety.log.rows
    last = rows[-1] if rows else None
    return {"faults": fault_report(safety.faults, rows, gt, brain_rows, t_end),
            "safety": {"watchdog_states_s": state_durations(rows, 0.0, t_end),
                       "rejected": {c: n for c, n in (last.rejected if last else ()) if n},
                       "missing_sensors": list(safety.missing),
                       "last_error": last.last_error if last else ""}}


def _crowd_log(loop: Loop):
    """The crowd model's proximity side log (``world/crowd_proximity.py``), if there is one."""
    try:
        crowd = loop.station.diagram.GetSubsystemByName("crowd")
    except RuntimeError:
        return None
    return getattr(getattr(crowd, "model", None), "proximity", None)


def _base_summary(loop: Loop, scenario: Scenario, facts: dict, m, clog) -> dict:
    return {
        "route": scenario.route, "driver": scenario.driver, "crowd": scenario.crowd,
        "seed": scenario.random_seed, "lighting": loop.station.lighting,
        "sim_time_s": facts["sim_time_s"], "wall_time_s": facts["wall_time_s"],
        "rtf": facts["rtf"], "setup_wall_s": facts["setup_wall_s"],
        "cpu_s": facts["cpu_s"], "cpu_s_per_sim_s": facts["cpu_s_per_sim_s"],
        "peak_rss_mb": facts["peak_rss_mb"],
        "worker_peak_rss_mb": facts["worker_peak_rss_mb"],
        "executor": facts["executor"], "parallel_modules": facts["parallel_modules"],
        "waits": {m: dataclasses.asdict(w) for m, w in loop.trace.waits().items()},
        "distance_m": m.distance_m, "avg_speed_mps": m.avg_speed_mps,
        "max_speed_mps": m.max_speed_mps, "route_length_m": loop.route.length,
        "progress_m": m.progress_m,
        "lateral_dev_median_m": m.lateral_dev_median_m,
        "lateral_dev_p95_m": m.lateral_dev_p95_m,
        "collisions": clog.count(robot_at_fault=True),
        "collisions_not_at_fault": clog.count(robot_at_fault=False),
        "finished": facts["stop_reason"] == "finished", "stop_reason": facts["stop_reason"],
        "oracles": list(scenario.oracles),
        "collision_events": [
            {"time_s": round(e.time, 3), "other": e.other, "kind": e.kind,
             "robot_speed_mps": round(e.robot_speed, 3), "robot_at_fault": e.robot_at_fault}
            for e in clog.events],
        "camera_frames": loop.trace.released_count("camera"),
        "lrf_scans": loop.trace.released_count("lrf"),
    }


def _collision_xy(loop: Loop, log: np.ndarray) -> np.ndarray:
    times = [e.time for e in loop.station.collision_log.events if e.robot_at_fault]
    if not times or len(log) == 0:
        return np.zeros((0, 2))
    idx = np.clip(np.searchsorted(log[:, 0], times), 0, len(log) - 1)
    return log[idx, 1:3]


def write_outputs(loop: Loop, scenario: Scenario, summary: dict, out: Path) -> None:
    """trace.csv, schedule.csv, landmark_matches.csv, trajectory.png, timeline PNGs,
    summary.json (last)."""
    world = load_world(scenario.world.campus)
    log = loop.station.ground_truth_log.array()
    loop.trace.write_csv(out / "trace.csv")
    _write_schedule(loop, out / "schedule.csv")
    if loop.brain_log is not None and loop.brain_log.matches:
        write_landmark_matches(out / "landmark_matches.csv", loop.route,
                               loop.brain_log.matches, log)
    boxes, circles = world.campus.footprint_arrays()
    plot_trajectory(out / "trajectory.png", roads=world.topo.road_polylines(), boxes=boxes,
                    circles=circles, route=loop.route.points, log=log,
                    collisions_xy=_collision_xy(loop, log),
                    title=(f"{scenario.route} ({loop.route.length:.1f} m), {scenario.crowd} "
                           f"crowd, {scenario.driver} driver: {summary['distance_m']:.1f} m in "
                           f"{summary['sim_time_s']:.0f} s"))
    t_end = summary["sim_time_s"]
    t0 = max(0.0, t_end / 2 - TIMELINE_WINDOW_S / 2)
    draw_timelines(load_trace(out / "trace.csv"), t0, min(t_end, t0 + TIMELINE_WINDOW_S), out)
    (out / COMPLETE_MARKER).write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")


def format_summary(s: dict) -> str:
    rows = [
        ("route", f"{s['route']} ({s['route_length_m']:.1f} m), {s['crowd']} crowd, "
                  f"{s['driver']} driver, seed {s['seed']}, {s['lighting']}"),
        ("finished", f"{s['finished']} ({s['stop_reason']})"),
        ("distance", f"{s['distance_m']:.1f} m"),
        ("time", f"{s['sim_time_s']:.1f} s sim, {s['wall_time_s']:.1f} s wall"),
        ("avg speed", f"{s['avg_speed_mps']:.3f} m/s (max {s['max_speed_mps']:.3f})"),
        ("RTF", f"{s['rtf']:.2f}x real time, {s['cpu_s_per_sim_s']:.2f} CPU-s per sim-s "
                f"({s['executor']})"),
        ("collisions", f"{s['collisions']} robot at fault, {s['collisions_not_at_fault']} "
                       "others walked into the robot"),
        ("lateral dev", f"median {s['lateral_dev_median_m']:.2f} m, "
                        f"p95 {s['lateral_dev_p95_m']:.2f} m"),
        ("oracles", ", ".join(s["oracles"]) or "none"),
    ]
    if "loc_error_median_m" in s:
        rows.append(("loc error", f"median {s['loc_error_median_m']:.2f} m, p75 "
                                  f"{s['loc_error_p75_m']:.2f} m, max {s['loc_error_max_m']:.2f} m"
                                  f" (paper: median 0.97, max 7.15)"))
    if "landmark_matches" in s:
        rows.append(("landmarks", f"{s['landmark_matches']} matches, error median "
                                  f"{s['landmark_match_error_median_m']:.2f} m, p95 "
                                  f"{s['landmark_match_error_p95_m']:.2f} m, "
                                  f"{s['landmark_match_outliers']} over 3 m"))
    if s.get("safety"):
        sf = s["safety"]
        rows.append(("safety", ", ".join(f"{k} {v:.1f} s" for k, v in
                                         sf["watchdog_states_s"].items()) + (
            "; dropped " + ", ".join(f"{n} {c}" for c, n in sf["rejected"].items())
            if sf["rejected"] else "")))
    for f in s.get("faults", []):
        seen = (f"noticed at {f['noticed_s']:.2f} s by {f['noticed_by']}"
                if f.get("noticed_s") is not None else "not noticed")
        rows.append(("fault", f"{f['spec']}: {seen}; {f['outcome']}"))
    if "avoidance_time_s" in s:
        rows.append(("avoiding", f"{s['avoidance_time_s']:.1f} s"))
        rows.append(("guidance", ", ".join(f"{k} {100 * v:.0f}%"
                                           for k, v in s["guidance_modes"].items())))
    return "\n".join(f"{k:>12}: {v}" for k, v in rows)


def write_graphviz(diagram: Diagram, path: Path) -> None:
    """``diagram``'s ``GetGraphvizString`` to ``path``, as Drake's hardware_sim.py writes it
    (the plant's ports split into inputs and outputs)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(diagram.GetGraphvizString(options={"plant/split": "I/O"}),
                    encoding="utf-8")


def simulate(scenario: Scenario, options: SimulateOptions) -> dict:
    """Run ``scenario`` and write its outputs under ``options.out``; return the summary."""
    setup_start = time.perf_counter()
    faults = check_faults(scenario)  # a bad --fault fails before anything is built
    stage = StagedOutput(options.out)  # a bad --out fails now, not after the run
    world = load_world(scenario.world.campus)
    meshcat = None
    if options.meshcat or options.record:
        meshcat = start_meshcat(options.meshcat_host)
    artifacts = None
    if needs_artifacts(scenario):
        artifacts = ensure_artifacts(scenario, world, progress=options.progress)
    with stage:
        station = MakeStation(scenario, world=world, meshcat=meshcat,
                              trace=TimingTrace(stage.path / "trace.csv"))
        loop = MakeLoop(
            station, scenario=scenario, world=world, meshcat=meshcat, artifacts=artifacts,
            frames=dashboard_window(scenario, options.frames, options.video),
            frames_dir=frames_dir(stage.path, options.frames),
            record_streams=needs_streams(options.exports))
        _apply_overruns(loop, faults)
        if options.graphviz:
            write_graphviz(loop.diagram, Path(options.graphviz))
        setup = time.perf_counter() - setup_start
        if meshcat is not None and options.record:
            meshcat.StartRecording(set_visualizations_while_recording=options.meshcat)
        facts = run_loop(loop, scenario, options.progress)
        facts["setup_wall_s"] = setup
        summary = _summary(loop, scenario, facts)
        summary |= write_exports(loop, stage.path, options.exports, options.video)
        write_outputs(loop, scenario, summary, stage.path)
        stage.commit()
    if meshcat is not None and options.record:
        meshcat.StopRecording()
        meshcat.PublishRecording()
        record = Path(options.record)
        record.parent.mkdir(parents=True, exist_ok=True)
        record.write_text(meshcat.StaticHtml())
        print(f"{'replay':>12}: {record}")
    print(format_summary(summary))
    frames = ", frames/" if options.frames is not None else ""
    print(f"{'outputs':>12}: {options.out}/ (trajectory.png, timeline_fig14_all.png, "
          f"trace.csv, schedule.csv, landmark_matches.csv, summary.json{frames})")
    if "exports" in summary:
        print(f"{'exports':>12}: {export_files(summary['exports'])}")
    return summary

