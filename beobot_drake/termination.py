"""SIGTERM and SIGINT end a command the way an error does: unwinding, one line, 128 + N.

Python's default SIGTERM kills the process on the spot, so no ``finally`` or
context manager runs and a run's staging directory (``output_dir.py``) stays
behind; SIGINT unwinds as ``KeyboardInterrupt`` but ends in a traceback. In
``stop_signals_unwind`` SIGTERM raises ``Terminated`` instead, and
``signal_exit`` turns either into its message and exit code.

A signal that lands while Drake is calling back into Python (an event
handler, an output port) raises inside the callback, where the simulator may
swallow the exception; so the handlers also record the signal, and
``raise_if_stopped`` (called between simulation chunks) raises it again.
"""

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class Terminated(Exception):
    """Raised in the main thread when the process receives SIGTERM."""


_pending: list[int] = []


def _raise_terminated(signum: int, frame: object) -> None:
    _pending.append(signum)
    raise Terminated()


def _raise_interrupt(signum: int, frame: object) -> None:
    _pending.append(signum)
    raise KeyboardInterrupt()


def raise_if_stopped() -> None:
    """Raise ``Terminated`` / ``KeyboardInterrupt`` if a stop signal arrived in the block."""
    if _pending:
        raise Terminated() if _pending[0] == signal.SIGTERM else KeyboardInterrupt()


@contextmanager
def stop_signals_unwind() -> Iterator[None]:
    """Within the block SIGTERM raises ``Terminated`` and SIGINT ``KeyboardInterrupt``, and
    both are remembered for ``raise_if_stopped`` (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = (signal.signal(signal.SIGTERM, _raise_terminated),
                signal.signal(signal.SIGINT, _raise_interrupt))
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous[0])
        signal.signal(signal.SIGINT, previous[1])
        _pending.clear()


def signal_exit(err: BaseException) -> tuple[str, int]:
    """(one-line message, exit code) for a ``Terminated`` or ``KeyboardInterrupt``."""
    signum = signal.SIGTERM if isinstance(err, Terminated) else signal.SIGINT
    name = signal.Signals(signum).name
    return f"stopped by {name}", 128 + signum
