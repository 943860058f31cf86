"""ComputePool: the worker threads that run TimedModule computes while the simulator advances.

DESIGN.md "Parallel execution". A declared latency is a promise: a result
triggered at t is read by nobody before t + latency. ``TimedModule`` submits
the compute of a module whose latency is at least ``min_latency`` here at the
trigger and collects it at the release. Threads, not processes: the computes
that are worth moving (features, road recognition, landmark matching, the
planner) spend their time in OpenCV and NumPy, which release the GIL, and a
thread shares the module's algorithm objects and trained artifacts with no
copy. The camera render, which holds an EGL context bound to one thread and
does not release the GIL, runs in a process of its own
(``systems/render_worker.py``).

Each module has at most one compute in flight (its next trigger waits for the
memory of the last one), so a pool of one thread per module never queues.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any

DEFAULT_MIN_LATENCY_S = 0.004


class ComputePool:
    """A thread pool shared by the TimedModules of one run; ``close`` ends its threads."""

    def __init__(self, workers: int, *, min_latency: float = DEFAULT_MIN_LATENCY_S) -> None:
        if workers < 1:
            raise ValueError(f"ComputePool: workers must be >= 1, got {workers!r}")
        if not min_latency >= 0.0:
            raise ValueError(f"ComputePool: min_latency must be >= 0 s, got {min_latency!r}")
        self.min_latency = float(min_latency)
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="compute")

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        return self._executor.submit(fn, *args)

    def close(self) -> None:
        """Wait for the computes in flight, then end the threads (idempotent)."""
        self._executor.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> ComputePool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
