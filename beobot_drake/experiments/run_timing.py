"""End-to-end timing of one run from its ``trace.csv`` (DESIGN.md "Timing trace").

The chains of ``analysis.timing.CHAINS`` (camera -> motor command, LRF ->
motor command, camera -> location; cf. the paper's timelines, Figs. 5, 10,
12, 14) as plain JSON: median, 95th percentile, max and count in seconds. A
chain a run does not have (no camera, no localization) is left out.
"""

from __future__ import annotations

import math
from pathlib import Path

from beobot_drake.analysis.timing import chains
from beobot_drake.analysis.trace_io import load_trace

TRACE = "trace.csv"


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def trace_timing(folder: str | Path) -> dict:
    """``{chain name: {median_s, p95_s, max_s, count}}`` from ``folder/trace.csv``."""
    trace = load_trace(Path(folder) / TRACE, strict=False)
    return {name: {"median_s": _finite(c.latency.median), "p95_s": _finite(c.latency.p95),
                   "max_s": _finite(c.latency.max), "count": c.latency.count}
            for name, c in chains(trace).items()}
