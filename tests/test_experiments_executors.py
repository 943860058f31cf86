"""Experiment runs on both executors: same summaries, failures recorded, resume (issue 12).

A tiny sweep through the CLI: ATHL, manual driver without localization,
camera off, 5 s per run, start offsets 0 and 20 m and one beyond the route's
end (100 km), which fails in the simulator set-up. Each executor runs it
with 2 workers; the Dask one on a LocalCluster on 127.0.0.1.
"""

import json
import time
from pathlib import Path

import pytest

from beobot_drake.apps.experiment_runner import ExecutorOptions, run_experiment
from beobot_drake.cli import main
from beobot_drake.experiments.results import run_facts
from beobot_drake.experiments.sweep_grid import parse_sweep, sweep_specs

SETS = ["start_offset_m=0,20,100000", "station.camera.enabled=false",
        "manual_driver.localize=false"]
BASE = ["route=ATHL", "crowd=low", "driver=manual", "duration=5.0",
        "station.camera.enabled=false", "manual_driver.localize=false"]


def _sweep(out: Path, executor: str) -> tuple[int, float]:
    argv = ["sweep", "--route", "ATHL", "--driver", "manual", "--seeds", "1", "--duration",
            "5", "--out", str(out), "--executor", executor, "--workers", "2", "--no-progress"]
    for s in SETS:
        argv += ["--set", s]
    start = time.perf_counter()
    rc = main(argv)
    return rc, time.perf_counter() - start


def _runs(out: Path) -> dict[str, dict]:
    """run key -> {summary (wall fields dropped), failed record, task}."""
    found = {}
    for folder in sorted((out / "runs").iterdir()):
        if folder.name.startswith("."):
            continue
        task = json.loads((folder / "task.json").read_text())
        entry = {"task": task}
        if (folder / "summary.json").exists():
            summary = json.loads((folder / "summary.json").read_text())
            entry["summary"] = run_facts(summary)
            assert "wall_time_s" in summary and "wall_time_s" not in entry["summary"]
            entry["timing"] = json.loads((folder / "timing.json").read_text())
        if (folder / "failed.json").exists():
            entry["failed"] = json.loads((folder / "failed.json").read_text())
        found[folder.name] = entry
    return found


@pytest.fixture(scope="module")
def local_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    rc, _ = _sweep(out, "local")
    assert rc == 1  # one run fails
    return out


@pytest.fixture(scope="module")
def dask_out(tmp_path_factory):
    out = tmp_path_factory.mktemp("dask")
    rc, wall = _sweep(out, "dask")
    assert rc == 1
    assert wall < 60.0, f"the Dask sweep took {wall:.1f} s"
    return out


def test_local_pool_and_dask_give_the_same_summaries(local_out, dask_out):
    local, dask = _runs(local_out), _runs(dask_out)
    assert set(local) == set(dask) and len(local) == 3  # keys are the scenario hashes
    done = [k for k in local if "summary" in local[k]]
    assert len(done) == 2
    for key in done:
        assert local[key]["summary"] == dask[key]["summary"]
        assert local[key]["timing"] == dask[key]["timing"]
    offsets = sorted(local[k]["task"]["labels"]["start_offset_m"] for k in done)
    assert offsets == [0.0, 20.0]
    progress = sorted(local[k]["summary"]["progress_m"] for k in done)
    assert progress[0] < 20.0 < progress[1]  # the runs really started where they were told


def test_a_raising_task_is_recorded_and_the_others_finish(local_out, dask_out):
    for out in (local_out, dask_out):
        runs = _runs(out)
        failed = [r for r in runs.values() if "failed" in r]
        assert len(failed) == 1
        rec = failed[0]
        assert rec["task"]["labels"]["start_offset_m"] == 100000.0
        assert "beyond the end of route ATHL" in rec["failed"]["error"]
        assert "Traceback" in rec["failed"]["traceback"]
        key = rec["failed"]["key"]
        assert "Traceback" in (out / "runs" / key / "error.txt").read_text()
        assert "summary" not in rec
        text = (out / "sweep.md").read_text()
        assert "3 runs, 1 failed" in text and key in text


def test_resume_skips_finished_runs_and_reruns_the_rest(local_out, tmp_path):
    axes, constants = parse_sweep(["start_offset_m=0,20"])
    specs = sweep_specs(axes, 1, BASE + constants)
    before = _runs(local_out)
    keys = [k for k in before if "summary" in before[k]]
    first = sorted(keys, key=lambda k: before[k]["task"]["labels"]["start_offset_m"])
    kept, redo = local_out / "runs" / first[0], local_out / "runs" / first[1]
    kept_mtime = (kept / "summary.json").stat().st_mtime_ns
    (redo / "summary.json").unlink()
    records = run_experiment(specs, local_out, ExecutorOptions("local", 1, progress=False))
    status = {r.key: r.outcome.status for r in records}
    assert status == {first[0]: "cached", first[1]: "ran"}
    assert (kept / "summary.json").stat().st_mtime_ns == kept_mtime
    after = _runs(local_out)
    assert after[first[1]]["summary"] == before[first[1]]["summary"]  # same seed, same run
