"""TimingTrace: the side log of every module trigger and release.

DESIGN.md "Timing trace": module, trigger time, release time, input stamps,
lineage and measured wall compute. It never influences behaviour; it is what
``beobot timing`` and the Fig. 5/10/12/14-style charts are built from. The CSV
layout is documented in ``CSV_COLUMNS``.
"""

import csv
import json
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


class TimingTrace:
    """Append-only log shared by all TimedModules of one run."""

    def __init__(self) -> None:
        self.rows: list[TraceRow] = []
        self._open: dict[tuple[str, int], TraceRow] = {}

    def trigger(self, row: TraceRow) -> None:
        """Record a trigger; a pending row is completed later by ``release``."""
        self.rows.append(row)
        if row.status == "pending":
            self._open[(row.module, row.seq)] = row

    def release(self, module: str, seq: int, t: float) -> None:
        row = self._open.pop((module, seq), None)
        if row is not None:
            row.status = "released"
            row.release_t = t

    def discard(self, module: str, seq: int) -> None:
        """A pending trigger whose compute published nothing (status ``none``)."""
        self._open.pop((module, seq), None)

    def released(self, module: str) -> list[TraceRow]:
        return [r for r in self.rows if r.module == module and r.status == "released"]

    def write_csv(self, path: str | Path) -> None:
        with open(path, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(CSV_COLUMNS)
            for r in self.rows:
                w.writerow((r.module, r.subsystem, r.output, r.seq, repr(float(r.trigger_t)),
                            "" if r.release_t is None else repr(float(r.release_t)), r.status,
                            repr(float(r.latency_s)), repr(float(r.wall_s)),
                            repr(float(r.wait_s)),
                            json.dumps(r.inputs, separators=(",", ":")),
                            json.dumps(r.sources, separators=(",", ":"))))
