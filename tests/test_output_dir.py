"""A run's output directory never looks complete when it is not."""

import pytest

from beobot_drake.output_dir import COMPLETE_MARKER, StagedOutput


def test_commit_moves_files_and_marker(tmp_path):
    out = tmp_path / "out"
    with StagedOutput(out) as stage:
        (stage.path / "trace.csv").write_text("a")
        (stage.path / COMPLETE_MARKER).write_text("{}")
        (stage.path / "sub").mkdir()
        (stage.path / "sub" / "x.png").write_text("p")
        assert not out.exists()
        stage.commit()
    assert sorted(p.name for p in out.rglob("*")) == ["sub", COMPLETE_MARKER, "trace.csv",
                                                       "x.png"]
    assert not list(tmp_path.glob(".out.partial-*"))


def test_failed_run_leaves_old_output_and_no_partial(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / COMPLETE_MARKER).write_text("old")
    with pytest.raises(RuntimeError), StagedOutput(out) as stage:
        (stage.path / "trace.csv").write_text("half")
        raise RuntimeError("simulated crash")
    assert (out / COMPLETE_MARKER).read_text() == "old"
    assert not (out / "trace.csv").exists()
    assert not list(tmp_path.glob(".out.partial-*"))
