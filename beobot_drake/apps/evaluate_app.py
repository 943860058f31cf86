"""``beobot evaluate``: the paper's §4 protocol on an executor, then ``OUT/report.md``.

Builds the protocol's task list (``experiments.protocol``), runs what is not
cached under ``OUT/runs/`` (``experiment_runner``) and writes the report,
``runs.csv`` and the figures (``experiments.report``). Returns 0 when every
run finished without error, 1 when some failed (their errors are in the
report and in their run folders).
"""

from __future__ import annotations

import time
from pathlib import Path

from beobot_drake.apps.experiment_runner import ExecutorOptions, RunRecord, run_experiment
from beobot_drake.experiments.protocol import parse_drivers, protocol_specs
from beobot_drake.experiments.report import ReportMeta, write_report
from beobot_drake.experiments.results import RunResult


def as_results(records: list[RunRecord]) -> list[RunResult]:
    """The pure rows the report takes (labels, seed, key, status, summary, timing, error)."""
    return [RunResult(labels=dict(r.spec.labels), seed=r.spec.seed, key=r.key,
                      status=r.outcome.status, summary=r.outcome.summary,
                      timing=r.outcome.timing, error=r.outcome.error) for r in records]


def evaluate(protocol: str, seeds: int, out: str, *, drivers: str | None = None,
             overlays: list[str] | None = None, scenario_file: str | None = None,
             options: ExecutorOptions | None = None) -> tuple[Path, list[RunResult]]:
    """Run the protocol into ``out``; return the report path and the results."""
    driver_list = parse_drivers(drivers)
    specs = protocol_specs(protocol, seeds, driver_list, overlays)
    options = options or ExecutorOptions()
    start = time.perf_counter()
    records = run_experiment(specs, out, options, scenario_file, desc=f"evaluate {protocol}")
    results = as_results(records)
    meta = ReportMeta(title=f"Evaluation: protocol {protocol}, seeds 1-{seeds}, "
                            f"drivers {', '.join(driver_list)}",
                      command_overlays=tuple(overlays or ()),
                      wall_time_s=time.perf_counter() - start, executor=options.executor)
    return write_report(out, results, meta), results


def evaluate_main(args) -> int:
    """Dispatch of ``beobot evaluate`` (parsed arguments from ``cli.py``)."""
    report, results = evaluate(
        args.protocol, args.seeds, args.out, drivers=args.drivers, overlays=args.overlays,
        scenario_file=args.scenario,
        options=ExecutorOptions(args.executor, args.workers, args.scheduler,
                                progress=not args.no_progress))
    failed = sum(r.status == "failed" for r in results)
    print(f"{len(results)} runs ({failed} failed): {report}")
    return 1 if failed else 0
