"""TimingTrace: the side log of every module trigger and release.

DESIGN.md "Timing trace": module, trigger time, release time, input stamps,
lineage and measured wall compute. It never influences behaviour; it is what
``beobot timing`` and the Fig. 5/10/12/14-style charts are built from. The CSV
layout is documented in ``CSV_COLUMNS``.

A trace given a ``path`` streams (issue 14 §5): the rows no longer pending are
appended to that CSV in chunks while the run goes on, so a long run's memory
stays flat; ``rows`` then holds only the rows not yet written, and the
summary's figures come from running counts (``released_count``, ``waits``).
The file is the one ``write_csv`` writes in memory, row for row.
"""

import csv
import json
import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

CSV_COLUMNS = ("module", "subsystem", "output", "seq", "trigger_t", "release_t", "status",
               "latency_s", "wall_s", "wait_s", "inputs", "sources")


@dataclass
class TraceRow:
    """One trigger of one module; ``status`` is pending, released, dropped or none."""

    module: str
    subsystem: str
    output: str
    seq: int
    trigger_t: float
    status: str
    latency_s: float = 0.0
    wall_s: float = 0.0
    # Wall seconds the simulator waited for this compute on a ComputePool worker.
    wait_s: float = 0.0
    # CPU seconds of the thread that computed (reading inputs included); not in the CSV.
    cpu_s: float = 0.0
    release_t: float | None = None
    inputs: dict[str, float] = field(default_factory=dict)
    sources: dict[str, float] = field(default_factory=dict)


# Rows a streaming trace keeps in memory before it writes the settled ones.
CHUNK_ROWS = 512


@dataclass
class Waits:
    """How often and how long (wall s) the simulator waited for one module's computes."""

    count: int = 0
    total_s: float = 0.0
    max_s: float = 0.0

    def add(self, wait_s: float) -> None:
        self.count += 1
        self.total_s += wait_s
        self.max_s = max(self.max_s, wait_s)


class TimingTrace:
    """Append-only log shared by all TimedModules of one run; with ``path``, streamed there.

    A row is final once it is no longer pending (``release`` and ``discard``
    complete a pending one), so the longest prefix of such rows can be
    written; a pending row holds back those after it until it settles.
    """

    def __init__(self, path: str | Path | None = None, *, chunk_rows: int | None = None) -> None:
        chunk_rows = CHUNK_ROWS if chunk_rows is None else chunk_rows
        if chunk_rows < 1:
            raise ValueError(f"TimingTrace chunk_rows = {chunk_rows!r}: must be >= 1")
        self.rows: list[TraceRow] = []
        self._open: dict[tuple[str, int], TraceRow] = {}
        self._released: Counter[str] = Counter()
        self._path = None if path is None else Path(path)
        self._chunk = chunk_rows
        self._file = None
        self._writer = None
        self._written_waits: dict[str, Waits] = {}
        if self._path is not None:
            self._file = open(self._path, "w", newline="")
            self._writer = csv.writer(self._file)
            self._writer.writerow(CSV_COLUMNS)

    def trigger(self, row: TraceRow) -> None:
        """Record a trigger; a pending row is completed later by ``release``."""
        self.rows.append(row)
        if row.status == "pending":
            self._open[(row.module, row.seq)] = row
        if self._writer is not None and len(self.rows) >= self._chunk:
            self._flush(final=False)

    def release(self, module: str, seq: int, t: float) -> None:
        row = self._open.pop((module, seq), None)
        if row is not None:
            row.status = "released"
            row.release_t = t
            self._released[module] += 1

    def discard(self, module: str, seq: int) -> None:
        """A pending trigger whose compute published nothing (status ``none``)."""
        self._open.pop((module, seq), None)

    def released(self, module: str) -> list[TraceRow]:
        """The released rows of ``module`` held in memory (all of them unless streaming)."""
        return [r for r in self.rows if r.module == module and r.status == "released"]

    def released_count(self, module: str) -> int:
        """How many of ``module``'s triggers were released, streamed rows included."""
        return self._released[module]

    def waits(self) -> dict[str, Waits]:
        """Per module that waited: its computes' waits, streamed rows included."""
        out = {m: Waits(w.count, w.total_s, w.max_s) for m, w in self._written_waits.items()}
        _add_waits(out, self.rows)
        return out

    def write_csv(self, path: str | Path) -> None:
        """Every row to ``path``; a streaming trace writes its rest and closes its file."""
        if self._writer is None:
            with open(path, "w", newline="") as f:
                w = csv.writer(f)
                w.writerow(CSV_COLUMNS)
                w.writerows(_csv_row(r) for r in self.rows)
            return
        self._flush(final=True)
        if self._file is not None:
            self._file.close()
            self._file = None
        if Path(path).resolve() != self._path.resolve():
            shutil.copyfile(self._path, path)

    def _flush(self, final: bool) -> None:
        """Write the settled prefix of ``rows`` (all of them when ``final``) and drop it."""
        n = len(self.rows)
        if not final:
            n = next((i for i, r in enumerate(self.rows) if r.status == "pending"), n)
        if n == 0:
            return
        done, self.rows = self.rows[:n], self.rows[n:]
        self._writer.writerows(_csv_row(r) for r in done)
        _add_waits(self._written_waits, done)


def _add_waits(out: dict[str, Waits], rows: list[TraceRow]) -> None:
    for r in rows:
        if r.wait_s > 0.0:
            out.setdefault(r.module, Waits()).add(r.wait_s)


def _csv_row(r: TraceRow) -> tuple:
    return (r.module, r.subsystem, r.output, r.seq, repr(float(r.trigger_t)),
            "" if r.release_t is None else repr(float(r.release_t)), r.status,
            repr(float(r.latency_s)), repr(float(r.wall_s)), repr(float(r.wait_s)),
            json.dumps(r.inputs, separators=(",", ":")),
            json.dumps(r.sources, separators=(",", ":")))
