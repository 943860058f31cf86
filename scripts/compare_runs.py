#!/usr/bin/env python3
"""Compare two ``beobot simulate`` output directories for the same seed and scenario.

    .venv/bin/python scripts/compare_runs.py out/before out/after

``trace.csv`` is compared row by row without its wall-clock columns (``wall_s``,
``wait_s``), and ``summary.json`` key by key without the fields that measure
the host rather than the run (wall and CPU times, the real-time factor, peak
memory). Prints what differs; exit status 1 if anything does.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

TRACE_HOST_COLUMNS = ("wall_s", "wait_s")
SUMMARY_HOST_WORDS = ("wall", "cpu", "rtf", "rss")


def trace_rows(run: Path) -> list[dict[str, str]]:
    """The rows of ``run/trace.csv`` without the host's timing columns."""
    with open(run / "trace.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in TRACE_HOST_COLUMNS}
                for row in csv.DictReader(f)]


def without_host_fields(value: object) -> object:
    """``value`` (parsed JSON) without keys that name a host measurement."""
    if isinstance(value, dict):
        return {k: without_host_fields(v) for k, v in value.items()
                if not any(w in k.lower() for w in SUMMARY_HOST_WORDS)}
    if isinstance(value, list):
        return [without_host_fields(v) for v in value]
    return value


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[2].strip(), file=sys.stderr)
        return 2
    a, b = Path(argv[0]), Path(argv[1])
    same = True
    ta, tb = trace_rows(a), trace_rows(b)
    if ta != tb:
        same = False
        pairs = zip(ta, tb, strict=False)
        first = next((i for i, (x, y) in enumerate(pairs) if x != y), min(len(ta), len(tb)))
        print(f"trace.csv: {len(ta)} vs {len(tb)} rows, first difference at row {first}")
    sa = without_host_fields(json.loads((a / "summary.json").read_text()))
    sb = without_host_fields(json.loads((b / "summary.json").read_text()))
    for key in sorted(set(sa) | set(sb)):
        if sa.get(key) != sb.get(key):
            same = False
            print(f"summary.json {key}: {sa.get(key)!r} vs {sb.get(key)!r}")
    print(f"trace.csv ({len(ta)} rows) and summary.json: " + ("identical" if same else "differ"))
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
