"""One experiment task as a worker runs it: (scenario, seed, run folder) -> outcome.

The function is importable by reference (``beobot_drake.apps.run_task.run_task``),
so a process-pool or Dask worker imports the installed package and receives
only strings (``RunTask``). Drake is imported inside the call, in the worker.
It runs ``simulate`` (the same code as ``beobot simulate``) into the run
folder, writes the run's end-to-end timing (``timing.json``), and on any
exception records the traceback (``error.txt``, ``failed.json``) and returns
a failed outcome instead of raising, so one bad run never stops the others.
"""

from __future__ import annotations

import contextlib
import json
import os
import traceback
from pathlib import Path

from beobot_drake.experiments.run_cache import (
    TIMING,
    clear_failure,
    read_summary,
    record_failure,
)
from beobot_drake.experiments.task import RunTask, TaskOutcome

# One BLAS/OpenMP thread per run: the executor already runs one run per core.
THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
STDOUT = "stdout.txt"


def limit_threads(environ: dict | None = None) -> None:
    """Set the ``THREAD_ENV`` variables to 1 in ``environ`` (default ``os.environ``)."""
    env = os.environ if environ is None else environ
    for name in THREAD_ENV:
        env[name] = "1"


def scenario_from_yaml(text: str, source: str):
    """The ``Scenario`` a ``RunTask`` carries (``yaml.safe_dump`` of its dict), validated."""
    from pydrake.common.yaml import yaml_load_typed

    from beobot_drake.config import Scenario
    from beobot_drake.scenario_loading import validate

    scenario = yaml_load_typed(schema=Scenario, data=text, defaults=Scenario())
    validate(scenario, source)
    return scenario


def run_task(task: RunTask) -> TaskOutcome:
    """Simulate ``task`` into ``task.run_dir``; never raises for a failing run."""
    limit_threads()
    folder = Path(task.run_dir)
    folder.mkdir(parents=True, exist_ok=True)
    clear_failure(folder)
    try:
        from beobot_drake.apps.simulate_job import SimulateOptions, simulate
        from beobot_drake.experiments.run_timing import trace_timing

        scenario = scenario_from_yaml(task.scenario_yaml, f"task {task.key}")
        # simulate prints its summary; keep it with the run, off the progress bar.
        with open(folder / STDOUT, "w") as out, contextlib.redirect_stdout(out):
            simulate(scenario, SimulateOptions(out=str(folder), progress=False))
        timing = trace_timing(folder)
        (folder / TIMING).write_text(json.dumps(timing, indent=2, sort_keys=True) + "\n")
        return TaskOutcome(task.key, "ran", summary=read_summary(folder), timing=timing)
    except Exception as err:  # noqa: BLE001 - every failure is recorded, none stops the others
        record = record_failure(folder, task.key, f"{type(err).__name__}: {err}",
                                traceback.format_exc())
        return TaskOutcome(task.key, "failed", error=record["error"])
