"""Experiment task keys change with the code (a run cache never answers for other code)."""

from beobot_drake.apps.experiment_runner import project_version
from beobot_drake.apps.source_fingerprint import package_fingerprint, source_fingerprint


def test_the_fingerprint_follows_the_sources(tmp_path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "a.py").write_text("x = 1\n")
    (pkg / "sub" / "b.yaml").write_text("k: 1\n")
    (pkg / "notes.txt").write_text("not code")
    first = source_fingerprint([pkg])
    assert source_fingerprint([pkg]) == first
    (pkg / "notes.txt").write_text("still not code")
    (pkg / "__pycache__").mkdir()
    (pkg / "__pycache__" / "a.py").write_text("cache")
    assert source_fingerprint([pkg]) == first
    (pkg / "sub" / "b.yaml").write_text("k: 2\n")
    assert source_fingerprint([pkg]) != first


def test_the_task_version_carries_the_package_fingerprint() -> None:
    version = project_version()
    assert version.endswith("+" + package_fingerprint()[:12])
