"""A run's output directory never looks complete when it is not, and holds one run."""

import errno
import os
from pathlib import Path

import pytest

from beobot_drake import output_dir
from beobot_drake.output_dir import COMPLETE_MARKER, MANIFEST, OutputDirError, StagedOutput


def _run(out, files: dict[str, str]) -> None:
    with StagedOutput(out) as stage:
        for name, text in files.items():
            (stage.path / name).parent.mkdir(parents=True, exist_ok=True)
            (stage.path / name).write_text(text)
        stage.commit()


def _partials(tmp_path) -> list:
    return list(tmp_path.rglob(".out.partial-*"))


def test_commit_moves_files_and_marker(tmp_path):
    out = tmp_path / "out"
    with StagedOutput(out) as stage:
        (stage.path / "trace.csv").write_text("a")
        (stage.path / COMPLETE_MARKER).write_text("{}")
        (stage.path / "sub").mkdir()
        (stage.path / "sub" / "x.png").write_text("p")
        assert not out.exists()
        stage.commit()
    assert sorted(p.name for p in out.rglob("*")) == [MANIFEST, "sub", COMPLETE_MARKER,
                                                       "trace.csv", "x.png"]
    assert not _partials(tmp_path)


def test_failed_run_leaves_old_output_and_no_partial(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / COMPLETE_MARKER).write_text("old")
    with pytest.raises(RuntimeError), StagedOutput(out) as stage:
        (stage.path / "trace.csv").write_text("half")
        raise RuntimeError("simulated crash")
    assert (out / COMPLETE_MARKER).read_text() == "old"
    assert not (out / "trace.csv").exists()
    assert not _partials(tmp_path)


def test_a_file_or_a_path_through_a_file_is_refused_before_the_run(tmp_path):
    (tmp_path / "f").write_text("mine")
    for bad in (tmp_path / "f", tmp_path / "f" / "out"):
        with pytest.raises(OutputDirError, match=f"output directory {bad}: .*(is a file|"
                                                 "is not a directory)"):
            StagedOutput(bad)
    assert (tmp_path / "f").read_text() == "mine"


def test_an_existing_target_on_another_file_system_gets_every_file(tmp_path, monkeypatch):
    # A mount point: a rename from outside it fails with EXDEV, as os.replace
    # does across file systems.
    out = tmp_path / "mnt"
    out.mkdir()
    real_replace = os.replace

    def inside(path) -> bool:
        return Path(path).is_relative_to(out)

    def cross_device(src, dst):
        if inside(dst) and not inside(src):
            raise OSError(errno.EXDEV, "Invalid cross-device link", str(src))
        real_replace(src, dst)

    monkeypatch.setattr(output_dir.os, "replace", cross_device)
    _run(out, {"trace.csv": "t", COMPLETE_MARKER: "{}"})
    assert (out / "trace.csv").read_text() == "t" and (out / COMPLETE_MARKER).is_file()
    assert not _partials(tmp_path)


def test_a_new_run_replaces_the_old_runs_files_and_keeps_the_users(tmp_path):
    out = tmp_path / "out"
    _run(out, {"trace.csv": "1", "timeline.png": "1", "frames/dashboard_0001.png": "1",
               COMPLETE_MARKER: "1"})
    (out / "notes.txt").write_text("the user's")
    _run(out, {"trace.csv": "2", COMPLETE_MARKER: "2"})
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == [
        MANIFEST, "notes.txt", COMPLETE_MARKER, "trace.csv"]
    assert (out / "trace.csv").read_text() == "2"
