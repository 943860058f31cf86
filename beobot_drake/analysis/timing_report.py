"""``beobot timing``: the "analyze timing" use of DESIGN.md ("Who uses it", item 2).

Reads a run's ``trace.csv`` (and ``schedule.csv``), prints text tables of module
rates, data age at every consumer, end-to-end latency chains and compute vs
declared latency, and redraws the Figs. 5/10/12/14-style timelines for a window.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict
from pathlib import Path

from beobot_drake.analysis.timeline_chart import draw_timelines
from beobot_drake.analysis.timing import (
    chains,
    compute_vs_declared,
    data_age,
    module_order,
    rates,
    waits,
)
from beobot_drake.analysis.trace_io import (
    ScheduleRow,
    Trace,
    TraceFileError,
    load_schedule,
    load_trace,
)
from beobot_drake.output_dir import file_completeness

DEFAULT_WINDOW_S = 10.0  # a 10 s window keeps a 50 Hz row readable in a 16 in chart


def _ms(seconds: float) -> str:
    return "-" if not math.isfinite(seconds) else f"{seconds * 1e3:.1f}"


def _hz(rate: float) -> str:
    return "-" if not math.isfinite(rate) else f"{rate:.3g}"


def _table(title: str, header: list[str], rows: list[list[str]], text_cols: int = 1) -> str:
    """Fixed-width table: the first ``text_cols`` columns left-aligned, numbers right-aligned."""
    if not rows:
        return f"{title}\n  (none in this trace)"
    widths = [max(len(r[c]) for r in [header, *rows]) for c in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  " + "  ".join(cell.ljust(w) if c < text_cols else cell.rjust(w)
                                for c, (cell, w) in enumerate(zip(cells, widths, strict=True)))
    return "\n".join([title, line(header), "  " + "-" * (sum(widths) + 2 * len(widths) - 2),
                      *(line(r) for r in rows)])


def format_report(trace: Trace, schedule: dict[str, ScheduleRow] | None) -> str:
    """The text report: rate, data-age, chain and compute-vs-declared tables."""
    t_start, t_end = trace.span()
    parts = [f"Timing report: {trace.path} ({len(trace)} rows, t = {t_start:.3f} to "
             f"{t_end:.3f} s)"]
    if trace.refused:
        shown = "; ".join(f"line {r.line}: {r.reason}" for r in trace.refused[:3])
        more = f" (and {len(trace.refused) - 3} more)" if len(trace.refused) > 3 else ""
        parts.append(f"REFUSED {len(trace.refused)} malformed row(s): {shown}{more}")
    order = module_order(trace)
    rate = rates(trace)
    parts.append(_table(
        "Module rates",
        ["module", "subsystem", "triggers", "released", "dropped", "pending", "none",
         "trigger Hz", "output Hz"],
        [[m, rate[m].subsystem, str(rate[m].triggers), str(rate[m].released),
          str(rate[m].dropped), str(rate[m].pending), str(rate[m].none),
          _hz(rate[m].trigger_hz), _hz(rate[m].output_hz)] for m in order], text_cols=2))
    age = data_age(trace)
    parts.append(_table(
        "Data age at consumers, trigger_t - stamp [ms]",
        ["module", "input", "n", "median", "p95", "max"],
        [[m, port, str(s.count), _ms(s.median), _ms(s.p95), _ms(s.max)]
         for m in order for (mod, port), s in sorted(age.items()) if mod == m], text_cols=2))
    chain = chains(trace)
    parts.append(_table(
        "End-to-end latency chains, sink release - source acquisition [ms]",
        ["chain", "modules", "n", "median", "p95", "max"],
        [[name, ",".join(c.modules), str(c.latency.count), _ms(c.latency.median),
          _ms(c.latency.p95), _ms(c.latency.max)] for name, c in chain.items()], text_cols=2))
    if schedule is None:
        parts.append("Compute vs declared latency\n  (no schedule.csv given or found)")
    else:
        comp = compute_vs_declared(trace, schedule)
        listed = order + [m for m in comp if m not in order]  # then never-triggered modules
        parts.append(_table(
            "Compute vs declared latency (wall time of compute())",
            ["module", "latency kind", "declared [ms]", "n", "wall median [ms]",
             "wall p95 [ms]", "over declared"],
            [[m, c.latency_kind or "unscheduled", _ms(c.declared_s), str(c.wall.count),
              _ms(c.wall.median), _ms(c.wall.p95),
              "-" if not math.isfinite(c.frac_over) else f"{100 * c.frac_over:.1f}%"]
             for m, c in ((m, comp[m]) for m in listed)], text_cols=2))
    wait = waits(trace)
    parts.append(_table(
        "Waits for parallel computes (wall time; the top module bounds the RTF)",
        ["module", "computes", "waited", "total [s]", "max [ms]", "share"],
        [[m, str(w.computes), str(w.waits), f"{w.total_s:.2f}", _ms(w.max_s),
          f"{100 * w.share:.0f}%"] for m, w in wait.items()])
        if wait else "Waits for parallel computes\n  (none: an inline run, or nothing waited)")
    return "\n\n".join(parts)


def _finite_or_none(obj):
    """JSON has no NaN: replace non-finite floats by null, recursively."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_finite_or_none(v) for v in obj]
    return obj


def report_json(trace: Trace, schedule: dict[str, ScheduleRow] | None) -> dict:
    """The report's numbers as a JSON-ready dict (seconds and Hz; null for undefined)."""
    ages: dict[str, dict] = {}
    for (module, port), s in data_age(trace).items():
        ages.setdefault(module, {})[port] = asdict(s)
    out = {
        "trace": str(trace.path),
        "rows": len(trace),
        "refused_rows": [asdict(r) for r in trace.refused],
        "rates": {m: asdict(r) for m, r in rates(trace).items()},
        "data_age": ages,
        "chains": {n: asdict(c) for n, c in chains(trace).items()},
        "waits": {m: asdict(w) for m, w in waits(trace).items()},
        "compute_vs_declared": None if schedule is None else
        {m: asdict(c) for m, c in compute_vs_declared(trace, schedule).items()},
    }
    return _finite_or_none(out)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="beobot timing", description=__doc__.splitlines()[0])
    p.add_argument("trace", type=Path, help="a run's trace.csv")
    p.add_argument("--schedule", type=Path, default=None,
                   help="schedule.csv (default: schedule.csv beside the trace, if present)")
    p.add_argument("--window", type=float, nargs=2, metavar=("T0", "T1"), default=None,
                   help=f"chart window in sim seconds (default: the first {DEFAULT_WINDOW_S:g} s)")
    p.add_argument("--out", type=Path, default=None,
                   help="chart directory (default: timeline/ beside the trace)")
    p.add_argument("--json", action="store_true",
                   help="print the numbers as one JSON object on the last stdout line")
    p.add_argument("--skip-bad-rows", action="store_true",
                   help="refuse malformed trace rows (counted in the report) instead of failing")
    return p


def timing_main(argv: list[str] | None = None) -> int:
    """CLI entry of ``beobot timing``; returns the exit code (2 for bad input)."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as e:  # argparse already printed usage or help
        return int(e.code or 0)
    try:
        trace = load_trace(args.trace, strict=not args.skip_bad_rows)
        schedule_path = args.schedule or args.trace.parent / "schedule.csv"
        schedule = None
        if args.schedule is not None or schedule_path.is_file():
            schedule = load_schedule(schedule_path)
        t_start, t_end = trace.span()
        t0, t1 = args.window or (t_start, max(min(t_end, t_start + DEFAULT_WINDOW_S),
                                              t_start + 1.0))
        if not t1 > t0:
            print(f"beobot timing: error: --window {t0:g} {t1:g}: T1 must be after T0",
                  file=sys.stderr)
            return 2
        charts = draw_timelines(trace, t0, t1, args.out or args.trace.parent / "timeline")
    except TraceFileError as e:
        print(f"beobot timing: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"beobot timing: error: {e.filename}: {e.strerror}", file=sys.stderr)
        return 2
    incomplete = file_completeness(args.trace)
    if incomplete is not None:
        print(f"beobot timing: warning: {incomplete}", file=sys.stderr)
    print(format_report(trace, schedule))
    print(f"\nTimeline charts for t = {t0:.4g} to {t1:.4g} s:")
    for path in charts:
        print(f"  {path}")
    if not charts:
        print("  (none: no modules in the trace)")
    if args.json:
        payload = report_json(trace, schedule)
        payload["window"] = [t0, t1]
        payload["charts"] = [str(p) for p in charts]
        print(json.dumps(payload, allow_nan=False))
    return 0
