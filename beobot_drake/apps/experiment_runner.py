"""Resolve task specs into runs, skip the cached ones, run the rest, collect the results.

``run_experiment`` is what ``beobot evaluate`` and ``beobot sweep`` share
(DESIGN.md "Experiments"): each ``TaskSpec`` becomes a scenario (its
overlays applied to the optional scenario file), a key (hash of the scenario,
seed and project version) and a folder ``OUT/runs/<key>/``. Specs with the
same key share one run. Finished runs (``summary.json``) are read back, the
others go to the executor, with a progress bar of runs done, failed and left.
"""

from __future__ import annotations

import importlib.metadata
from dataclasses import dataclass
from pathlib import Path

import yaml
from tqdm import tqdm

from beobot_drake.apps.executors import check_executor, run_tasks
from beobot_drake.apps.source_fingerprint import package_fingerprint
from beobot_drake.config import Scenario
from beobot_drake.experiments.run_cache import (
    is_done,
    read_summary,
    read_timing,
    run_dir,
    write_task,
)
from beobot_drake.experiments.run_timing import trace_timing
from beobot_drake.experiments.task import RunTask, TaskOutcome, TaskSpec
from beobot_drake.experiments.task_key import task_key
from beobot_drake.scenario_loading import load_scenario, scenario_dict


@dataclass(frozen=True)
class ExecutorOptions:
    executor: str = "local"
    workers: int | None = None
    scheduler: str | None = None
    progress: bool = True


@dataclass(frozen=True)
class RunRecord:
    """One spec and what became of its run."""

    spec: TaskSpec
    key: str
    run_dir: Path
    outcome: TaskOutcome


def project_version() -> str:
    """The installed ``beobot-drake`` version and the fingerprint of the code it runs
    (part of every task key: a change to the code is a new run)."""
    try:
        version = importlib.metadata.version("beobot-drake")
    except importlib.metadata.PackageNotFoundError:
        version = "unknown"
    return f"{version}+{package_fingerprint()[:12]}"


def resolve(spec: TaskSpec, out: Path, scenario_file: str | None,
            version: str) -> tuple[RunTask, Scenario]:
    """The ``RunTask`` of ``spec`` (its scenario after overlays, key and absolute folder)
    and the scenario. Raises ``ScenarioError`` (naming the key and value) for a bad overlay.
    """
    scenario = load_scenario(scenario_file, list(spec.overlays))
    data = scenario_dict(scenario)
    key = task_key(data, spec.seed, version)
    return RunTask(key=key, run_dir=str(run_dir(out, key).resolve()),
                   scenario_yaml=yaml.safe_dump(data, sort_keys=True), seed=spec.seed), scenario


def train_first(scenarios: list[Scenario], progress: bool) -> None:
    """Train the vision artifacts the runs need here, once each, before any worker starts.

    Workers would train them too (``training_job.ensure_artifacts`` trains once
    per cache however many processes ask), but here the training has a progress
    bar and a failure stops the command before it queues runs that cannot work.
    """
    from beobot_drake.apps.simulate_job import needs_artifacts
    from beobot_drake.apps.training_job import ensure_artifacts
    from beobot_drake.vision_artifacts import artifacts_dir
    from beobot_drake.world.loaded_world import load_world

    seen: set[Path] = set()
    for scenario in scenarios:
        if not needs_artifacts(scenario):
            continue
        world = load_world(scenario.world.campus)
        folder = artifacts_dir(scenario, world)
        if folder not in seen and not folder.is_dir():
            ensure_artifacts(scenario, world, progress=progress)
        seen.add(folder)


def _cached(task: RunTask) -> TaskOutcome:
    timing = read_timing(task.run_dir)
    if timing is None:  # a run made by `beobot simulate --out` into the cache, say
        try:
            timing = trace_timing(task.run_dir)
        except (OSError, ValueError):
            timing = None
    return TaskOutcome(task.key, "cached", summary=read_summary(task.run_dir), timing=timing)


def run_experiment(specs: list[TaskSpec], out: str | Path, options: ExecutorOptions,
                   scenario_file: str | None = None, desc: str = "runs") -> list[RunRecord]:
    """Run every spec not already done under ``out``; return one record per spec."""
    out = Path(out)
    workers = check_executor(options.executor, options.workers, options.scheduler)
    version = project_version()
    pairs = [resolve(s, out, scenario_file, version) for s in specs]  # all errors first
    resolved = [task for task, _ in pairs]
    unique: dict[str, tuple[TaskSpec, RunTask, Scenario]] = {}
    for spec, (task, scenario) in zip(specs, pairs, strict=True):
        unique.setdefault(task.key, (spec, task, scenario))
    outcomes: dict[str, TaskOutcome] = {}
    todo: list[RunTask] = []
    for spec, task, _ in unique.values():
        if is_done(task.run_dir):
            outcomes[task.key] = _cached(task)
        else:
            write_task(task.run_dir, task.key, spec, task.scenario_yaml)
            todo.append(task)
    train_first([sc for _, task, sc in unique.values() if task.key not in outcomes],
                options.progress)
    bar = tqdm(total=len(unique), initial=len(outcomes), desc=desc, unit="run",
               disable=not options.progress, dynamic_ncols=True)
    counts = {"done": len(outcomes), "failed": 0}

    def on_outcome(outcome: TaskOutcome) -> None:
        outcomes[outcome.key] = outcome
        counts["failed" if outcome.status == "failed" else "done"] += 1
        left = len(unique) - counts["done"] - counts["failed"]
        bar.set_postfix_str(f"done {counts['done']}, failed {counts['failed']}, left {left}",
                            refresh=False)
        bar.update(1)

    bar.set_postfix_str(f"done {counts['done']}, failed 0, left {len(todo)}", refresh=False)
    try:
        run_tasks(todo, executor=options.executor, workers=workers,
                  scheduler=options.scheduler, on_outcome=on_outcome)
    finally:
        bar.close()
    return [RunRecord(spec, task.key, Path(task.run_dir), outcomes[task.key])
            for spec, task in zip(specs, resolved, strict=True)]
