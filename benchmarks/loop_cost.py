"""Cost of one closed-loop run: RTF, CPU seconds per simulated second and where they go.

Issue 13: on a shared host wall time is noisy, CPU time much less so. For
each executor (``inline``, ``parallel``) in the same bench run: the RTF, the
CPU seconds per sim second of every process and thread of the run (the
simulator's process and the render worker), and a breakdown per sim second:
the render (the worker's CPU in parallel; the camera's compute, which is the
render, inline), each module's compute (its wall time), and the rest, which
is Drake and Python overhead (events, state copies, integration, ports).
A module's compute is the CPU time of the thread that ran it. Inline, the
render's rasterizer threads (llvmpipe) are not the camera's thread: their
CPU falls in the overhead there; the parallel run's render figure, the
worker process's whole CPU, is the exact one.
The waits say which module the simulator waited for: the one that bounds
the RTF.
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys

from beobot_drake.apps.simulate_job import needs_artifacts, run_loop
from beobot_drake.apps.training_job import ensure_artifacts
from beobot_drake.diagrams.loop import MakeLoop
from beobot_drake.diagrams.station import MakeStation
from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import load_world


def run_cost(overlays: list[str], executor: str) -> dict:
    """Run ``overlays`` with ``sim.executor=executor``; return its cost figures."""
    scenario = load_scenario(None, [*overlays, f"sim.executor={executor}"])
    world = load_world(scenario.world.campus)
    artifacts = ensure_artifacts(scenario, world, progress=False) \
        if needs_artifacts(scenario) else None
    station = MakeStation(scenario, world=world)
    loop = MakeLoop(station, scenario=scenario, world=world, artifacts=artifacts)
    facts = run_loop(loop, scenario, progress=False)
    sim_s = facts["sim_time_s"]
    per_module: dict[str, float] = {}
    calls: dict[str, list[float]] = {}
    waits: dict[str, float] = {}
    for r in loop.trace.rows:
        if r.status != "dropped":
            per_module[r.module] = per_module.get(r.module, 0.0) + r.cpu_s
            calls.setdefault(r.module, []).append(r.wall_s)
            if r.wait_s > 0:
                waits[r.module] = waits.get(r.module, 0.0) + r.wait_s
    render = (facts["cpu_s"] - facts["main_cpu_s"]) if loop.station.workers \
        else per_module.get("camera", 0.0)
    modules = {m: v / sim_s for m, v in sorted(per_module.items(), key=lambda kv: -kv[1])
               if not (m == "camera" and not loop.station.workers)}
    module_total = sum(v for m, v in modules.items() if m != "camera")
    return {
        "executor": executor, "rtf": facts["rtf"], "sim_s": sim_s,
        "wall_s": facts["wall_time_s"], "cpu_s_per_sim_s": facts["cpu_s_per_sim_s"],
        "breakdown_cpu_s_per_sim_s": {
            "render": render / sim_s,
            "modules": module_total,
            "drake_and_python_overhead": facts["cpu_s_per_sim_s"] - render / sim_s
            - module_total,
        },
        "module_compute_s_per_sim_s": {m: round(v, 4) for m, v in modules.items()},
        "module_median_ms": {e.name: {"median_ms": 1e3 * statistics.median(calls[e.name]),
                                      "declared_latency_ms": 1e3 * e.latency,
                                      "calls": len(calls[e.name])}
                             for e in loop.schedule if e.name in calls},
        "waits_s_per_sim_s": {m: round(v / sim_s, 4) for m, v in
                              sorted(waits.items(), key=lambda kv: -kv[1])},
        "parallel_modules": facts["parallel_modules"],
        # The bench process's peak covers every run before this one too.
        "peak_rss_mb": {"main": facts["peak_rss_mb"],
                        "render_worker": facts["worker_peak_rss_mb"]},
    }


def compare(overlays: list[str]) -> dict:
    """Inline, then parallel, on the same host in the same bench run; the RTF ratio.

    Each run is a process of its own, so that its peak RSS is its own.
    """
    runs = {}
    for executor in ("inline", "parallel"):
        cmd = [sys.executable, "-m", "benchmarks.loop_cost", executor, *overlays]
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed:\n{done.stderr[-3000:]}")
        runs[executor] = json.loads(done.stdout.strip().splitlines()[-1])
    return {**runs, "parallel_over_inline_rtf":
            runs["parallel"]["rtf"] / max(runs["inline"]["rtf"], 1e-9),
            "parallel_over_inline_cpu": runs["parallel"]["cpu_s_per_sim_s"]
            / max(runs["inline"]["cpu_s_per_sim_s"], 1e-9)}


if __name__ == "__main__":
    print(json.dumps(run_cost(sys.argv[2:], sys.argv[1])))
