"""Run results as rows: one ``RunResult`` per run, flattened for ``runs.csv`` and the tables.

A row holds the run's labels (study, route, crowd, driver, swept values),
seed, key and status, every scalar field of its summary, two derived
collision counts (§4.3 interventions: at-fault collisions above
``FAST_CONTACT_MPS``, since many happen while the robot creeps) and its
end-to-end timing chains (median and p95 per chain, in seconds).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

# An at-fault contact above this speed is one an observer would call a collision,
# not a bump while creeping (issue 12: several happen at 0.05-0.1 m/s).
FAST_CONTACT_MPS = 0.2
FRONT_COLUMNS = ("study", "route", "crowd", "driver", "seed", "key", "status", "error")


# Summary fields that measure the machine, not the run (wall clock, CPU, memory):
# they differ between executors and reruns; every other field must not.
MACHINE_FIELD_MARKERS = ("wall", "rtf", "cpu_s", "rss")


def is_machine_field(name: str) -> bool:
    """True for a summary field of wall-clock time, CPU time or memory (``wall_time_s``,
    ``rtf``, ``setup_wall_s``, ``cpu_s``, ``peak_rss_mb``, ...)."""
    return any(m in name for m in MACHINE_FIELD_MARKERS)


def run_facts(summary: dict) -> dict:
    """``summary`` without its machine fields: what the same scenario and seed must repeat."""
    return {k: v for k, v in summary.items() if not is_machine_field(k)}


@dataclass(frozen=True)
class RunResult:
    labels: dict
    seed: int
    key: str
    status: str
    summary: dict | None = None
    timing: dict | None = None
    error: str | None = None


def metric_applies(row: dict, metric: str) -> bool:
    """``finished`` means nothing for a run stopped at its ``duration`` (quick protocol, sweeps)."""
    return not (metric == "finished" and row.get("stop_reason") == "duration")


def chain_slug(name: str) -> str:
    """``'camera -> motor_command'`` -> ``'camera_to_motor_command'``."""
    return name.replace(" -> ", "_to_").replace(" ", "_")


def at_fault_events(summary: dict | None) -> list[dict]:
    """The summary's at-fault collision events (time, other, kind, robot speed)."""
    return [e for e in (summary or {}).get("collision_events", []) if e.get("robot_at_fault")]


def _scalar(v: object) -> bool:
    return isinstance(v, bool | int | float | str) and not (isinstance(v, float)
                                                            and math.isnan(v))


def flat_row(result: RunResult) -> dict:
    """One ``runs.csv`` row (scalars only; lists and dicts of the summary are left out)."""
    row: dict = {**result.labels, "seed": result.seed, "key": result.key,
                 "status": result.status, "error": result.error or ""}
    summary = result.summary or {}
    for k, v in summary.items():
        if k not in row and _scalar(v):
            row[k] = v
    if result.summary is not None:
        events = at_fault_events(summary)
        row["collisions_fast"] = sum(e.get("robot_speed_mps", 0.0) > FAST_CONTACT_MPS
                                     for e in events)
    for name, c in (result.timing or {}).items():
        slug = chain_slug(name)
        row[f"{slug}_median_s"] = c.get("median_s")
        row[f"{slug}_p95_s"] = c.get("p95_s")
    return row


def write_runs_csv(path: str | Path, rows: list[dict]) -> None:
    """``runs.csv``: the label columns first, then every other column in first-seen order."""
    columns = [c for c in FRONT_COLUMNS if any(c in r for r in rows)]
    for r in rows:
        columns += [c for c in r if c not in columns]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, restval="")
        w.writeheader()
        w.writerows(rows)
