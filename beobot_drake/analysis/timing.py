"""Timing statistics from a run's trace (DESIGN.md "Timing model", "Timing trace").

What the paper reports per module in its timelines (Figs. 5, 10, 12, 14; §3.1,
§3.2): throughput, how stale each input is when a module reads it (e.g. the ~3 s
landmark match that odometry compensates, §3.1), end-to-end latency from a sensor
to the motor command, and compute time against the declared latency. Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from beobot_drake.analysis.trace_io import ScheduleRow, Trace

# Chains of DESIGN.md "Timing trace": (name, station source port, sink output port).
CHAINS = (
    ("camera -> motor_command", "camera_image", "motor_command"),
    ("lrf -> motor_command", "laser_scan", "motor_command"),
    ("camera -> location", "camera_image", "location"),
)
# Row order of the paper's timelines: sensors on top (camera first, as in Figs. 5, 10),
# then perception, localization, navigation; the motor command is the bottom row (Fig. 14).
SENSOR_ORDER = ("camera_image", "imu", "laser_scan", "wheel_encoders")
SUBSYSTEM_ORDER = ("station", "localization", "road", "navigation", "driver")


@dataclass(frozen=True)
class Summary:
    """count, median, 95th percentile and max of a sample (NaN when empty)."""

    count: int
    median: float
    p95: float
    max: float


@dataclass(frozen=True)
class ChainStats:
    """End-to-end latency sink release - source acquisition over the sink's released rows."""

    source: str
    sink: str
    modules: tuple[str, ...]
    latency: Summary


@dataclass(frozen=True)
class ComputeStats:
    """Measured wall compute vs the declared latency of one module."""

    latency_kind: str
    declared_s: float
    wall: Summary
    frac_over: float  # fraction of computed triggers whose wall time exceeded declared_s


@dataclass(frozen=True)
class WaitStats:
    """How often and how long (wall s) the simulator waited for one module's computes.

    Parallel runs only (DESIGN.md "Parallel execution"): the module waited for
    most is the one that bounds the real-time factor.
    """

    computes: int  # computes that ran (not dropped)
    waits: int  # of them, those the simulator had to wait for
    total_s: float
    max_s: float
    share: float  # total_s over all modules' total waits


@dataclass(frozen=True)
class RateStats:
    """Trigger and output counts of one module and its achieved rates [Hz]."""

    subsystem: str
    triggers: int
    released: int
    dropped: int
    pending: int
    none: int
    trigger_hz: float
    output_hz: float


def summarize(values: np.ndarray | list[float]) -> Summary:
    """Summary of the finite entries of ``values``."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return Summary(0, math.nan, math.nan, math.nan)
    return Summary(int(v.size), float(np.median(v)), float(np.percentile(v, 95)), float(v.max()))


def _mean_rate(times: np.ndarray) -> float:
    """Events per second from the first to the last event; NaN for fewer than two events."""
    if times.size < 2:
        return math.nan
    span = float(times.max() - times.min())
    return (times.size - 1) / span if span > 0 else math.nan


def data_age(trace: Trace) -> dict[tuple[str, str], Summary]:
    """Age of each input when read, trigger_t - stamp, per (consumer module, input port).

    Dropped triggers read nothing and are left out.
    """
    ages: dict[tuple[str, str], list[float]] = {}
    for i in np.flatnonzero(trace.status != "dropped"):
        for port, stamp in trace.inputs[i].items():
            ages.setdefault((str(trace.module[i]), port), []).append(trace.trigger_t[i] - stamp)
    return {key: summarize(v) for key, v in ages.items()}


def chains(trace: Trace) -> dict[str, ChainStats]:
    """Latency chains of ``CHAINS`` present in the trace (sinks whose lineage has the source)."""
    found: dict[str, ChainStats] = {}
    for name, source, sink in CHAINS:
        rows = [i for i in np.flatnonzero((trace.output == sink) & (trace.status == "released"))
                if source in trace.sources[i]]
        if not rows:
            continue
        latency = [trace.release_t[i] - trace.sources[i][source] for i in rows]
        modules = tuple(dict.fromkeys(str(trace.module[i]) for i in rows))
        found[name] = ChainStats(source, sink, modules, summarize(latency))
    return found


def compute_vs_declared(trace: Trace,
                        schedule: dict[str, ScheduleRow]) -> dict[str, ComputeStats]:
    """Wall compute time against the schedule's declared latency, per module.

    Covers the trace's modules in trace order, then scheduled modules that never
    triggered (count 0). A module missing from the schedule gets declared_s = NaN.
    """
    stats: dict[str, ComputeStats] = {}
    traced = trace.modules()
    for module in traced + [m for m in schedule if m not in traced]:
        rows = (trace.module == module) & (trace.status != "dropped") & np.isfinite(trace.wall_s)
        wall = trace.wall_s[rows]
        entry = schedule.get(module)
        declared = entry.latency_s if entry is not None else math.nan
        over = float(np.mean(wall > declared)) if wall.size and declared > 0 else math.nan
        kind = entry.latency_kind if entry is not None else ""
        stats[module] = ComputeStats(kind, declared, summarize(wall), over)
    return stats


def waits(trace: Trace) -> dict[str, WaitStats]:
    """Per module with any wait: counts, total and longest wait, share of all waiting."""
    wait = trace.wait_s if trace.wait_s is not None else np.zeros(len(trace))
    grand = float(wait.sum())
    out: dict[str, WaitStats] = {}
    for module in trace.modules():
        mine = (trace.module == module) & (trace.status != "dropped")
        w = wait[mine]
        if np.any(w > 0):
            out[module] = WaitStats(int(mine.sum()), int(np.sum(w > 0)), float(w.sum()),
                                    float(w.max()), float(w.sum()) / grand)
    return dict(sorted(out.items(), key=lambda kv: -kv[1].total_s))


def rates(trace: Trace) -> dict[str, RateStats]:
    """Per module: triggers, releases, drops, pending, empty results, and achieved rates."""
    stats: dict[str, RateStats] = {}
    for module in trace.modules():
        mine = trace.module == module
        status = trace.status[mine]
        stats[module] = RateStats(
            subsystem=trace.module_info(module)[0],
            triggers=int(mine.sum()),
            released=int(np.sum(status == "released")),
            dropped=int(np.sum(status == "dropped")),
            pending=int(np.sum(status == "pending")),
            none=int(np.sum(status == "none")),
            trigger_hz=_mean_rate(trace.trigger_t[mine]),
            output_hz=_mean_rate(trace.release_t[mine & (trace.status == "released")]),
        )
    return stats


def module_order(trace: Trace) -> list[str]:
    """Modules in the paper's timeline row order (see ``SENSOR_ORDER``, ``SUBSYSTEM_ORDER``)."""
    def key(module: str) -> tuple:
        subsystem, output = trace.module_info(module)
        first = float(trace.trigger_t[trace.module == module].min())
        sensor_rank = SENSOR_ORDER.index(output) if output in SENSOR_ORDER else len(SENSOR_ORDER)
        sub_rank = SUBSYSTEM_ORDER.index(subsystem) if subsystem in SUBSYSTEM_ORDER \
            else len(SUBSYSTEM_ORDER)
        return (output == "motor_command", sub_rank, sensor_rank, first, module)
    return sorted(trace.modules(), key=key)
