"""``beobot sweep``: a grid of ``--set`` value lists x seeds on one route, then ``OUT/sweep.md``.

Use 2 of the project (README "Experiments"): what do the modules' rates and
latencies change in what the robot achieves? Each ``--set key=v1,v2,...``
with two or more values is an axis; every combination runs for seeds 1..N
(``experiments.sweep_grid``), cached under ``OUT/runs/`` like ``evaluate``.
"""

from __future__ import annotations

import time
from pathlib import Path

from beobot_drake.apps.evaluate_app import as_results
from beobot_drake.apps.experiment_runner import ExecutorOptions, run_experiment
from beobot_drake.experiments.results import RunResult
from beobot_drake.experiments.sweep_grid import parse_sweep, sweep_specs
from beobot_drake.experiments.sweep_report import SweepMeta, write_sweep_report
from beobot_drake.experiments.value_lists import ValueListError

# Keys a sweep sets itself: the route is --route and the seeds are --seeds.
FIXED_KEYS = {"route": "use --route", "random_seed": "use --seeds",
              "duration": "use --duration"}


def sweep(items: list[str], seeds: int, route: str, duration: float, out: str, *,
          driver: str = "autonomous", crowd: str = "low", scenario_file: str | None = None,
          options: ExecutorOptions | None = None) -> tuple[Path, list[RunResult]]:
    """Run the grid of ``items`` into ``out``; return the sweep report path and the results."""
    axes, constants = parse_sweep(items)
    if not axes:
        raise ValueListError("beobot sweep: give at least one --set key=v1,v2,... with two or "
                             "more values (a single value is a constant overlay)")
    for key in [a.key for a in axes] + [c.split("=", 1)[0] for c in constants]:
        if key in FIXED_KEYS:
            raise ValueListError(f"--set {key}=...: {key} is fixed by the sweep "
                                 f"({FIXED_KEYS[key]})")
    if not duration > 0:
        raise ValueListError(f"--duration {duration!r}: must be > 0 sim seconds")
    base = [f"route={route}", f"crowd={crowd}", f"driver={driver}", f"duration={duration}",
            *constants]
    specs = sweep_specs(axes, seeds, base, {"route": route, "crowd": crowd, "driver": driver})
    options = options or ExecutorOptions()
    start = time.perf_counter()
    records = run_experiment(specs, out, options, scenario_file, desc="sweep")
    results = as_results(records)
    meta = SweepMeta(axes=tuple(axes), constants=tuple(constants), route=route, crowd=crowd,
                     driver=driver, duration_s=duration, seeds=seeds,
                     wall_time_s=time.perf_counter() - start, executor=options.executor)
    return write_sweep_report(out, results, meta), results


def sweep_main(args) -> int:
    """Dispatch of ``beobot sweep`` (parsed arguments from ``cli.py``)."""
    report, results = sweep(
        args.overlays, args.seeds, args.route, args.duration, args.out, driver=args.driver,
        crowd=args.crowd, scenario_file=args.scenario,
        options=ExecutorOptions(args.executor, args.workers, args.scheduler,
                                progress=not args.no_progress))
    failed = sum(r.status == "failed" for r in results)
    print(f"{len(results)} runs ({failed} failed): {report}")
    return 1 if failed else 0
