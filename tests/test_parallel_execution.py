"""Parallel execution (DESIGN.md "Parallel execution"): the same run inline and in parallel.

A module whose declared latency allows it computes on a ComputePool thread;
the camera renders from a snapshot in a worker process. Nothing may depend on
wall time or on which thread ran a compute, so every trace row (its wall
columns aside) and every summary value (its wall-clock fields aside) must be
the same with ``sim.executor=inline`` and ``parallel``.
"""

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from beobot_drake.analysis.timing import waits
from beobot_drake.analysis.trace_io import load_trace
from beobot_drake.apps.simulate_job import SimulateOptions, make_simulator, simulate
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.render_process import RenderProcess
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.systems.compute_pool import ComputePool
from beobot_drake.systems.timed import TimedModule, attach_pool
from beobot_drake.timing_config import Latency, Timing
from beobot_drake.timing_trace import TimingTrace

# A real camera's delay (about one frame): with it the camera renders in a worker process.
CAMERA_LATENCY = "station.camera.timing.latency.mean=0.03"
# Wall-clock facts of a run: they may differ, nothing else may.
WALL_FIELDS = {"wall_time_s", "rtf", "setup_wall_s", "cpu_s", "cpu_s_per_sim_s",
               "peak_rss_mb", "worker_peak_rss_mb", "executor", "parallel_modules", "waits"}


class Counter(TimedModule):
    """Counts its triggers in memory; publishes nothing on every third; draws noise."""

    USES_RNG = True

    def __init__(self, timing: Timing, trace: TimingTrace, sleep_s: float) -> None:
        super().__init__(name="counter", timing=timing, subsystem="test", output_name="out",
                         trace=trace, seed=7)
        self._sleep = sleep_s

    def initial_memory(self) -> int:
        return 0

    def compute(self, t, inputs, memory, rng):
        time.sleep(self._sleep)  # a slow compute: the simulator must wait for it
        n = memory + 1
        value = None if n % 3 == 0 else (n, float(rng.normal()))
        return value, n


class Reader(TimedModule):
    """Records what it reads of the counter at 100 Hz."""

    def __init__(self, trace: TimingTrace, seen: list) -> None:
        super().__init__(name="reader", timing=Timing(period=0.01, offset=0.0005),
                         subsystem="test", output_name="none", trace=trace)
        self.DeclareTimedAbstractInput("out")
        self._seen = seen

    def compute(self, t, inputs, memory, rng):
        self._seen.append(inputs["out"])
        return None, memory


def _run_counter(timing: Timing, pool: ComputePool | None, sleep_s: float):
    trace, seen = TimingTrace(), []
    b = DiagramBuilder()
    counter = b.AddSystem(Counter(timing, trace, sleep_s))
    reader = b.AddSystem(Reader(trace, seen))
    b.Connect(counter.get_output_port(0), reader.GetInputPort("out"))
    diagram = b.Build()
    assert attach_pool([counter, reader], pool) == (["counter"] if pool else [])
    sim = Simulator(diagram)
    sim.AdvanceTo(1.02)  # a None result is in flight at the stop (the trigger at 1.0)
    # At the stop some computes are in flight: settled, they record what they published.
    counter.settle(counter.GetMyContextFromRoot(sim.get_context()))
    rows = [(r.module, r.seq, r.trigger_t, r.release_t, r.status, r.latency_s, r.inputs,
             r.sources) for r in trace.rows]
    return rows, seen, trace


@pytest.mark.parametrize("timing", [
    Timing(period=0.05, latency=Latency(mean=0.03)),
    Timing(period=0.05, latency=Latency(mean=0.12), busy_policy="skip"),
    Timing(period=0.05, latency=Latency(mean=0.12), busy_policy="pipeline", max_in_flight=3),
    Timing(period=0.05, latency=Latency(kind="normal", mean=0.08, std=0.03, min=0.01)),
], ids=["short", "skip", "pipeline", "normal"])
def test_a_module_on_a_worker_gives_the_inline_trace(timing: Timing) -> None:
    inline_rows, inline_seen, _ = _run_counter(timing, None, 0.002)
    with ComputePool(2, min_latency=0.004) as pool:
        rows, seen, trace = _run_counter(timing, pool, 0.002)
    assert rows == inline_rows
    assert seen == inline_seen
    assert any(r.status == "none" for r in trace.rows)  # the None results were exercised
    assert any(s is not None for s in seen)


def test_the_simulator_waits_for_a_slow_compute_and_records_the_wait(tmp_path) -> None:
    timing = Timing(period=0.05, latency=Latency(mean=0.03))
    inline_rows, _, _ = _run_counter(timing, None, 0.0)
    with ComputePool(1) as pool:
        rows, _, trace = _run_counter(timing, pool, 0.02)
    assert rows == inline_rows
    waited = [r.wait_s for r in trace.rows if r.module == "counter"]
    # Each 20 ms compute is collected almost at once: the sim outruns wall time.
    assert sum(waited) > 0.2
    path = tmp_path / "trace.csv"
    trace.write_csv(path)
    report = waits(load_trace(path))
    assert list(report) == ["counter"]  # the reader computes inline: never waited for
    assert report["counter"].total_s == pytest.approx(sum(waited), rel=1e-6)
    assert report["counter"].share == pytest.approx(1.0)


def test_a_module_below_the_pools_minimum_latency_stays_inline() -> None:
    trace = TimingTrace()
    fast = Counter(Timing(period=0.05, latency=Latency(mean=0.001)), trace, 0.0)
    with ComputePool(1, min_latency=0.004) as pool:
        assert attach_pool([fast], pool) == []
    assert not fast.parallel


def test_an_error_in_a_worker_compute_stops_the_run() -> None:
    class Broken(Counter):
        def compute(self, t, inputs, memory, rng):
            raise ValueError("bad frame 42")

    b = DiagramBuilder()
    broken = b.AddSystem(Broken(Timing(period=0.05, latency=Latency(mean=0.03)),
                                TimingTrace(), 0.0))
    diagram = b.Build()
    with ComputePool(1) as pool:
        attach_pool([broken], pool)
        with pytest.raises(ValueError, match="bad frame 42"):
            Simulator(diagram).AdvanceTo(0.2)


def test_the_render_worker_draws_the_station_cameras_frame(world) -> None:
    scenario = load_scenario(None, ["driver=manual", "manual_driver.localize=false",
                                    "crowd=high", "route=LIBR", "start_offset_m=60",
                                    "sim.executor=inline"])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    sim = make_simulator(loop, scenario)
    st = loop.station_system
    rgbd, crowd = st.GetSubsystemByName("camera_rgbd"), st.GetSubsystemByName("crowd")
    worker = RenderProcess(scenario)
    assert worker.pid is None  # no process until asked
    try:
        root = sim.get_context()
        for t in (0.5, 2.0):
            sim.AdvanceTo(t)
            station = rgbd.color_image_output_port().Eval(rgbd.GetMyContextFromRoot(root))
            q = st.GetOutputPort("robot_state").Eval(st.GetMyContextFromRoot(root))
            state = crowd.GetOutputPort("crowd_state").Eval(crowd.GetMyContextFromRoot(root))
            frame = worker.render_snapshot(q[0], q[1], q[2], state)
            assert np.array_equal(frame, station.data[:, :, :3])
        assert worker.cpu_s() > 0.0
        pid = worker.pid
    finally:
        worker.close()
    assert not _alive(pid)


def test_a_parallel_station_starts_its_render_worker_only_when_run(world) -> None:
    parallel = ["driver=manual", "manual_driver.localize=false", "sim.executor=parallel"]
    ideal = load_scenario(None, parallel)
    assert MakeStation(ideal, world=world).workers == ()  # no latency: at the trigger
    scenario = load_scenario(None, [*parallel, CAMERA_LATENCY])
    loop = MakeLoop(MakeStation(scenario, world=world), scenario=scenario, world=world)
    assert scenario.sim.executor == "parallel" and len(loop.station.workers) == 1
    assert loop.station.workers[0].pid is None
    worker = loop.station.workers[0]
    worker.start()
    pid = worker.pid
    assert _alive(pid)
    loop.station.close()
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and _alive(pid):
        time.sleep(0.1)
    assert not _alive(pid)


def _trace_rows(path: Path) -> list[dict]:
    with open(path) as f:
        return [{k: v for k, v in row.items() if k not in ("wall_s", "wait_s")}
                for row in csv.DictReader(f)]


def test_inline_and_parallel_autonomous_runs_are_identical(world, tmp_path) -> None:
    """20 s of the whole vision loop, camera on with a latency (so it renders in the worker
    process): the same trace and summary either way."""
    runs = {}
    for executor in ("inline", "parallel"):
        scenario = load_scenario(None, ["driver=autonomous", "route=ATHL", "duration=20",
                                        CAMERA_LATENCY, f"sim.executor={executor}"])
        out = tmp_path / executor
        runs[executor] = simulate(scenario, SimulateOptions(out=str(out), progress=False))
        assert runs[executor]["executor"] == executor
    assert "camera" in runs["parallel"]["parallel_modules"]
    assert runs["inline"]["parallel_modules"] == []
    inline, parallel = (_trace_rows(tmp_path / e / "trace.csv") for e in ("inline", "parallel"))
    assert len(inline) == len(parallel) > 5000
    assert inline == parallel
    assert runs["inline"]["camera_frames"] == 600
    assert {k: v for k, v in runs["inline"].items() if k not in WALL_FIELDS} == \
        {k: v for k, v in runs["parallel"].items() if k not in WALL_FIELDS}
    saved = json.loads((tmp_path / "parallel" / "summary.json").read_text())
    assert saved["executor"] == "parallel" and saved["cpu_s_per_sim_s"] > 0


def _children(pid: int) -> set[int]:
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def test_sigterm_to_a_parallel_run_leaves_no_worker_behind(tmp_path) -> None:
    cmd = [sys.executable, "-m", "beobot_drake.cli", "simulate", "--driver", "manual",
           "--set", "manual_driver.localize=false", "--set", CAMERA_LATENCY,
           "--set", "sim.executor=parallel", "--duration", "120",
           "--out", str(tmp_path / "run")]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.monotonic() + 120.0
        children: set[int] = set()
        while time.monotonic() < deadline and proc.poll() is None:
            # The render worker (spawned with its resource tracker) is a child process.
            children = _children(proc.pid)
            if len(children) >= 2:
                break
            time.sleep(0.5)
        assert proc.poll() is None, "the run ended before its workers started"
        assert children, "no worker process was started"
        time.sleep(3.0)  # let the run get under way
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20.0
        while time.monotonic() < deadline and any(_alive(c) for c in children):
            time.sleep(0.2)
        assert not [c for c in children if _alive(c)]
    finally:
        if proc.poll() is None:
            proc.kill()
