"""What ``beobot replay`` checks in an LCM log before playing it: its time order and its end.

A recorder writes events in arrival order, so their stamps never decrease. A
stamp out of that order (a clock jump, an event stamped an hour ahead) would
have the replay advance the diagram to it, an hour of simulation before the
next event; such events are skipped, as few as possible: the kept events are
a longest non-decreasing run of stamps in log order. A log whose last event
is incomplete (the recording was cut, the disk filled) ends in bytes that
``lcm.EventLog`` silently drops; the scan counts them.
"""

from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import lcm


@dataclass(frozen=True)
class LogScan:
    """Per event in log order: whether the replay keeps it; and the cut-off tail's size."""

    in_order: list[bool]
    # Bytes after the last whole event: > 0 when the log was cut mid-event.
    trailing_bytes: int

    @property
    def out_of_order(self) -> int:
        return self.in_order.count(False)


def scan_log(path: str | Path) -> LogScan:
    """Read every event's stamp and where the last whole event ends."""
    log = lcm.EventLog(str(path), "r")
    try:
        stamps, end = [], 0
        for event in log:
            stamps.append(event.timestamp)
            end = log.tell()
        size = log.size()
    finally:
        log.close()
    return LogScan(time_ordered(stamps), size - end)


def time_ordered(stamps: Sequence[int]) -> list[bool]:
    """Mask of a longest non-decreasing subsequence of ``stamps``: the fewest to skip.

    Patience sorting, O(n log n): ``tail_stamp[k]`` is the smallest last stamp of a
    kept run of length k + 1 so far, ``tail_index[k]`` its event, ``parent`` the
    event before each one in its run.
    """
    tail_stamp: list[int] = []
    tail_index: list[int] = []
    parent = [-1] * len(stamps)
    for i, t in enumerate(stamps):
        k = bisect_right(tail_stamp, t)
        parent[i] = tail_index[k - 1] if k > 0 else -1
        if k == len(tail_stamp):
            tail_stamp.append(t)
            tail_index.append(i)
        else:
            tail_stamp[k], tail_index[k] = t, i
    keep = [False] * len(stamps)
    i = tail_index[-1] if tail_index else -1
    while i >= 0:
        keep[i] = True
        i = parent[i]
    return keep
