"""SIGTERM and SIGINT end a command the way an error does: unwinding, one line, 128 + N.

Python's default SIGTERM kills the process on the spot, so no ``finally`` or
context manager runs and a run's staging directory (``output_dir.py``) stays
behind; SIGINT unwinds as ``KeyboardInterrupt`` but ends in a traceback. In
``stop_signals_unwind`` SIGTERM raises ``Terminated`` instead, and
``signal_exit`` turns either into its message and exit code.
"""

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class Terminated(Exception):
    """Raised in the main thread when the process receives SIGTERM."""


def _raise_terminated(signum: int, frame: object) -> None:
    raise Terminated()


@contextmanager
def stop_signals_unwind() -> Iterator[None]:
    """Within the block SIGTERM raises ``Terminated`` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def signal_exit(err: BaseException) -> tuple[str, int]:
    """(one-line message, exit code) for a ``Terminated`` or ``KeyboardInterrupt``."""
    signum = signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT
    name = signal.Signals(signum).name
    return f"stopped by {name}", 128 + signum
