"""Executors for experiment tasks: a local process pool or Dask distributed (issue 12).

Both take a list of ``RunTask`` and call ``run_task`` on each, one run per
worker process, and report every outcome as it arrives:

- ``local``: ``concurrent.futures.ProcessPoolExecutor`` with the ``spawn``
  start method (Drake and VTK are not fork-safe), ``workers`` processes
  (default ``os.cpu_count()``);
- ``dask``: a ``dask.distributed.Client``; on a ``LocalCluster`` of
  ``workers`` single-threaded worker processes on 127.0.0.1 when no
  ``scheduler`` is given, else on the cluster at ``scheduler``
  (``tcp://HOST:PORT``), whose workers must have the package installed and see
  the run folders (a shared file system).

No scheduler, queue or protocol of our own: the pool or Dask does that. The
worker processes get one BLAS/OpenMP thread each (``run_task.THREAD_ENV``).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import traceback
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed

from beobot_drake.apps.run_task import THREAD_ENV, limit_threads, run_task
from beobot_drake.experiments.run_cache import record_failure
from beobot_drake.experiments.task import RunTask, TaskOutcome

EXECUTORS = ("local", "dask")

OnOutcome = Callable[[TaskOutcome], None]


class ExecutorError(ValueError):
    """An unknown executor, a bad worker count, or flags that do not fit together."""


def check_executor(executor: str, workers: int | None, scheduler: str | None) -> int:
    """Validate the flags; return the worker count to use."""
    if executor not in EXECUTORS:
        raise ExecutorError(f"--executor {executor!r}: unknown executor; "
                            f"valid: {', '.join(EXECUTORS)}")
    if scheduler is not None and executor != "dask":
        raise ExecutorError(f"--scheduler {scheduler!r}: only with --executor dask")
    if scheduler is not None and not scheduler.startswith(("tcp://", "tls://", "inproc://")):
        raise ExecutorError(f"--scheduler {scheduler!r}: expected tcp://HOST:PORT")
    n = (os.cpu_count() or 1) if workers is None else workers
    if n < 1:
        raise ExecutorError(f"--workers {workers!r}: must be >= 1")
    return n


@contextlib.contextmanager
def _single_thread_env() -> Iterator[None]:
    """Worker processes inherit the environment at start: one BLAS thread each."""
    saved = {k: os.environ.get(k) for k in THREAD_ENV}
    limit_threads()
    try:
        yield
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def _lost(task: RunTask, err: BaseException) -> TaskOutcome:
    """A task whose worker died (or the pool broke): record it like any failure."""
    text = "".join(traceback.format_exception(err))
    record = record_failure(task.run_dir, task.key, f"{type(err).__name__}: {err}", text)
    return TaskOutcome(task.key, "failed", error=record["error"])


def run_local(tasks: list[RunTask], workers: int, on_outcome: OnOutcome) -> None:
    """Run ``tasks`` on a spawn-context process pool of ``workers`` processes."""
    if not tasks:
        return
    with _single_thread_env(), ProcessPoolExecutor(
            max_workers=min(workers, len(tasks)),
            mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(run_task, t): t for t in tasks}
        try:
            for fut in as_completed(futures):
                try:
                    outcome = fut.result()
                except Exception as err:  # noqa: BLE001 - a dead worker is one failed run
                    outcome = _lost(futures[fut], err)
                on_outcome(outcome)
        except BaseException:
            for fut in futures:
                fut.cancel()
            raise


def run_dask(tasks: list[RunTask], workers: int, scheduler: str | None,
             on_outcome: OnOutcome) -> None:
    """Run ``tasks`` on Dask: a local cluster of ``workers`` processes, or ``scheduler``."""
    if not tasks:
        return
    from dask.distributed import Client, LocalCluster
    from dask.distributed import as_completed as dask_completed

    with contextlib.ExitStack() as stack:
        stack.enter_context(_single_thread_env())
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=min(workers, len(tasks)), threads_per_worker=1, processes=True,
                host="127.0.0.1", dashboard_address=None))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(scheduler))
        # pure=False: a rerun after a failure must run again, not reuse a cached future.
        futures = {client.submit(run_task, t, key=f"beobot-run-{t.key}", pure=False): t
                   for t in tasks}
        by_key = {f.key: t for f, t in futures.items()}
        for fut in dask_completed(list(futures)):
            try:
                outcome = fut.result()
            except Exception as err:  # noqa: BLE001 - a killed worker is one failed run
                outcome = _lost(by_key[fut.key], err)
            on_outcome(outcome)


def run_tasks(tasks: list[RunTask], *, executor: str, workers: int, scheduler: str | None,
              on_outcome: OnOutcome) -> None:
    """Run ``tasks`` on ``executor``; ``on_outcome`` sees each outcome as it completes."""
    if executor == "local":
        run_local(tasks, workers, on_outcome)
    elif executor == "dask":
        run_dask(tasks, workers, scheduler, on_outcome)
    else:
        raise ExecutorError(f"--executor {executor!r}: unknown executor; "
                            f"valid: {', '.join(EXECUTORS)}")
