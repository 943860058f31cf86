"""The result cache: one folder per run under ``OUT/runs/<key>/`` (DESIGN.md "Experiments").

A folder with ``summary.json`` is a finished run (``simulate`` writes it
last, through a staged output directory) and is never rerun. A folder
without it is run again, whether the run was interrupted or failed. A failed
run leaves ``error.txt`` (the traceback) and ``failed.json`` (key, error,
traceback) and does not stop the others. ``task.json`` records the labels and
overlays the run was made from, so a folder explains itself.
"""

from __future__ import annotations

import json
from pathlib import Path

from beobot_drake.experiments.task import TaskSpec

SUMMARY = "summary.json"
FAILED = "failed.json"
ERROR = "error.txt"
TASK = "task.json"
TIMING = "timing.json"
SCENARIO = "scenario.yaml"


def runs_root(out: str | Path) -> Path:
    return Path(out) / "runs"


def run_dir(out: str | Path, key: str) -> Path:
    """``OUT/runs/<key>``."""
    return runs_root(out) / key


def is_done(folder: str | Path) -> bool:
    """A run is done when its ``summary.json`` exists."""
    return (Path(folder) / SUMMARY).is_file()


def read_json(path: Path) -> dict | None:
    """The JSON object in ``path``, or None if it is missing or unreadable."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def read_summary(folder: str | Path) -> dict | None:
    return read_json(Path(folder) / SUMMARY)


def read_timing(folder: str | Path) -> dict | None:
    return read_json(Path(folder) / TIMING)


def write_task(folder: str | Path, key: str, spec: TaskSpec, scenario_yaml: str) -> None:
    """Record what the run is made of (before it runs, so a crash still explains itself)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / TASK).write_text(json.dumps(
        {"key": key, "labels": spec.labels, "seed": spec.seed, "overlays": list(spec.overlays)},
        indent=2, sort_keys=True) + "\n")
    (folder / SCENARIO).write_text(scenario_yaml)


def record_failure(folder: str | Path, key: str, error: str, traceback_text: str) -> dict:
    """Write ``error.txt`` and ``failed.json``; return the failure record."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    record = {"key": key, "error": error, "traceback": traceback_text}
    (folder / ERROR).write_text(traceback_text or error)
    (folder / FAILED).write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    return record


def clear_failure(folder: str | Path) -> None:
    """Remove an earlier failure's files before a rerun."""
    for name in (ERROR, FAILED):
        (Path(folder) / name).unlink(missing_ok=True)
