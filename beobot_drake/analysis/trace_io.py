"""Read a run's timing trace and static schedule (DESIGN.md "Timing model", "Timing trace").

``out/trace.csv`` holds one row per trigger of every TimedModule; ``out/schedule.csv``
holds the declared timing (formats: notes/trace_format.md). Both are read into
columnar numpy form for ``analysis.timing``. The trace never influences behaviour;
these readers only look at it.

Malformed input raises ``TraceFileError`` naming the file, line, column and value.
With ``strict=False`` a malformed trace row is refused instead and recorded in
``Trace.refused`` (line and reason), so no row is ever lost silently.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

TRACE_COLUMNS = (
    "module", "subsystem", "output", "seq", "trigger_t", "release_t",
    "status", "latency_s", "wall_s", "inputs", "sources",
)
SCHEDULE_COLUMNS = (
    "module", "subsystem", "output", "trigger", "period", "offset",
    "latency_kind", "latency_s", "policy", "transport_delay",
)
STATUSES = ("released", "dropped", "pending", "none")


class TraceFileError(ValueError):
    """A trace or schedule file is unreadable or malformed; the message names file and line."""


class _RowError(ValueError):
    """One malformed field: the column and the reason (the caller adds file and line)."""

    def __init__(self, column: str, reason: str) -> None:
        super().__init__(f"column '{column}': {reason}")


@dataclass(frozen=True)
class RefusedRow:
    """A trace row refused under ``strict=False``: its line number and why."""

    line: int
    reason: str


@dataclass(frozen=True)
class Trace:
    """The trace as columns: row ``i`` of every array is one trigger.

    ``release_t`` is NaN unless ``status == "released"``; ``latency_s`` and ``wall_s``
    are NaN where the file left them empty. ``inputs[i]`` maps input port -> stamp and
    ``sources[i]`` maps station source port -> acquisition time (lineage of the output).
    """

    path: Path
    module: np.ndarray
    subsystem: np.ndarray
    output: np.ndarray
    seq: np.ndarray
    trigger_t: np.ndarray
    release_t: np.ndarray
    status: np.ndarray
    latency_s: np.ndarray
    wall_s: np.ndarray
    inputs: tuple[dict[str, float], ...]
    sources: tuple[dict[str, float], ...]
    refused: tuple[RefusedRow, ...] = ()
    # Wall seconds the simulator waited for each compute (parallel runs); 0 where the
    # file has no ``wait_s`` column (traces written before it existed, inline runs).
    wait_s: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.module.size)

    def modules(self) -> list[str]:
        """Module names in order of first appearance in the file."""
        return list(dict.fromkeys(self.module.tolist()))

    def module_info(self, module: str) -> tuple[str, str]:
        """(subsystem, output) of ``module``, from its first row."""
        i = int(np.flatnonzero(self.module == module)[0])
        return str(self.subsystem[i]), str(self.output[i])

    def span(self) -> tuple[float, float]:
        """(earliest trigger, latest trigger or release) in the trace; (0, 0) if empty."""
        if len(self) == 0:
            return 0.0, 0.0
        end = np.nanmax(np.concatenate([self.trigger_t, self.release_t]))
        return float(self.trigger_t.min()), float(end)


@dataclass(frozen=True)
class ScheduleRow:
    """One module's declared timing (a row of schedule.csv). Empty numbers read as NaN."""

    module: str
    subsystem: str
    output: str
    trigger: str
    period: float
    offset: float
    latency_kind: str
    latency_s: float
    policy: str
    transport_delay: float


def _open_rows(path: Path, required: tuple[str, ...]):
    """Yield (line, {column: text}, None) per non-blank data row, or (line, None, problem).

    The header must hold every ``required`` column; extra columns are ignored.
    """
    try:
        handle = path.open(newline="", encoding="utf-8")
    except OSError as e:
        raise TraceFileError(f"{path}: cannot open: {e.strerror}") from None
    with handle:
        reader = csv.reader(handle)
        try:
            header = next(reader, None)
            if header is None:
                raise TraceFileError(f"{path}: empty file, expected header {','.join(required)}")
            header = [h.strip() for h in header]
            dupes = sorted({h for h in header if header.count(h) > 1})
            if dupes:
                raise TraceFileError(f"{path}:1: duplicate header column(s) {dupes}")
            missing = [c for c in required if c not in header]
            if missing:
                raise TraceFileError(
                    f"{path}:1: header lacks column(s) {missing}; got {header}")
            for fields in reader:
                if not fields or all(not f.strip() for f in fields):
                    continue
                if len(fields) != len(header):
                    yield reader.line_num, None, (
                        f"expected {len(header)} fields, got {len(fields)}")
                    continue
                yield reader.line_num, dict(zip(header, fields, strict=True)), None
        except csv.Error as e:
            raise TraceFileError(f"{path}:{reader.line_num}: CSV syntax: {e}") from None
        except UnicodeDecodeError as e:
            raise TraceFileError(f"{path}: not UTF-8 text ({e.reason})") from None


def _text(row: dict[str, str], column: str) -> str:
    value = row[column].strip()
    if not value:
        raise _RowError(column, "empty")
    return value


def _number(row: dict[str, str], column: str, *, optional: bool = False) -> float:
    text = row[column].strip()
    if not text and optional:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise _RowError(column, f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise _RowError(column, f"not a finite number: {text!r}")
    return value


def _stamp_map(row: dict[str, str], column: str) -> dict[str, float]:
    text = row[column].strip()
    if not text:
        return {}
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise _RowError(column, f"bad JSON ({e.msg}): {text!r}") from None
    if not isinstance(obj, dict):
        raise _RowError(column, f"expected a JSON object {{port: stamp}}: {text!r}")
    for key, stamp in obj.items():
        ok = isinstance(stamp, int | float) and not isinstance(stamp, bool)
        if not ok or not math.isfinite(stamp):
            raise _RowError(column, f"stamp of {key!r} is not a finite number: {stamp!r}")
    return {k: float(v) for k, v in obj.items()}


def _parse_trace_row(row: dict[str, str]) -> tuple:
    seq_text = _text(row, "seq")
    if not seq_text.isdigit():
        raise _RowError("seq", f"not a non-negative integer: {seq_text!r}")
    status = _text(row, "status")
    if status not in STATUSES:
        raise _RowError("status", f"{status!r} is not one of {STATUSES}")
    trigger_t = _number(row, "trigger_t")
    release_t = _number(row, "release_t", optional=True)
    if status == "released":
        if math.isnan(release_t):
            raise _RowError("release_t", "empty for a released row")
        if release_t < trigger_t:
            raise _RowError("release_t", f"{release_t!r} is before trigger_t {trigger_t!r}")
    elif not math.isnan(release_t):
        raise _RowError("release_t", f"must be empty when status is {status!r}: {release_t!r}")
    return (
        _text(row, "module"), _text(row, "subsystem"), _text(row, "output"), int(seq_text),
        trigger_t, release_t, status,
        _number(row, "latency_s", optional=True), _number(row, "wall_s", optional=True),
        _stamp_map(row, "inputs"), _stamp_map(row, "sources"),
        _number(row, "wait_s", optional=True) if "wait_s" in row else 0.0,
    )


def load_trace(path: str | Path, *, strict: bool = True) -> Trace:
    """Read ``trace.csv`` (notes/trace_format.md) into a ``Trace``.

    strict: raise ``TraceFileError`` on the first malformed row; otherwise refuse it and
    list it in ``Trace.refused``. A bad header or unreadable file always raises.
    """
    path = Path(path)
    parsed: list[tuple] = []
    refused: list[RefusedRow] = []
    for line, row, problem in _open_rows(path, TRACE_COLUMNS):
        if row is not None:
            try:
                parsed.append(_parse_trace_row(row))
                continue
            except _RowError as e:
                problem = str(e)
        if strict:
            raise TraceFileError(f"{path}:{line}: {problem}")
        refused.append(RefusedRow(line, problem))
    cols = list(zip(*parsed, strict=True)) if parsed else [()] * (len(TRACE_COLUMNS) + 1)
    return Trace(
        path=path,
        module=np.array(cols[0], dtype=str),
        subsystem=np.array(cols[1], dtype=str),
        output=np.array(cols[2], dtype=str),
        seq=np.array(cols[3], dtype=np.int64),
        trigger_t=np.array(cols[4], dtype=float),
        release_t=np.array(cols[5], dtype=float),
        status=np.array(cols[6], dtype=str),
        latency_s=np.array(cols[7], dtype=float),
        wall_s=np.array(cols[8], dtype=float),
        inputs=tuple(cols[9]),
        sources=tuple(cols[10]),
        refused=tuple(refused),
        wait_s=np.nan_to_num(np.array(cols[11], dtype=float)),
    )


def load_schedule(path: str | Path) -> dict[str, ScheduleRow]:
    """Read ``schedule.csv`` into {module: ScheduleRow} in file order; any bad row raises."""
    path = Path(path)
    entries: dict[str, ScheduleRow] = {}
    for line, row, problem in _open_rows(path, SCHEDULE_COLUMNS):
        try:
            if row is None:
                raise TraceFileError(f"{path}:{line}: {problem}")
            trigger = _text(row, "trigger")
            if trigger != "periodic" and not (trigger.startswith("after:") and trigger[6:]):
                raise _RowError("trigger", f"expected 'periodic' or 'after:<module>': {trigger!r}")
            entry = ScheduleRow(
                module=_text(row, "module"), subsystem=_text(row, "subsystem"),
                output=_text(row, "output"), trigger=trigger,
                period=_number(row, "period", optional=True),
                offset=_number(row, "offset", optional=True),
                latency_kind=_text(row, "latency_kind"),
                latency_s=_number(row, "latency_s", optional=True),
                policy=_text(row, "policy"),
                transport_delay=_number(row, "transport_delay", optional=True),
            )
        except _RowError as e:
            raise TraceFileError(f"{path}:{line}: {e}") from None
        if entry.module in entries:
            raise TraceFileError(f"{path}:{line}: column 'module': duplicate {entry.module!r}")
        entries[entry.module] = entry
    return entries
