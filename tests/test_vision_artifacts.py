"""The artifact cache's build-once lock (``vision_artifacts.build_once``).

Training the real artifacts takes minutes, so these tests give ``build_once``
a tiny builder that writes one file; the locking, staging and renaming are the
real code that ``ensure_artifacts`` runs.
"""

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace

import pytest

from beobot_drake.vision_artifacts import (
    LANDMARKS_FILE,
    MANIFEST_FILE,
    UnusableSet,
    build_once,
    load_artifacts,
    lock_path,
    save_artifacts,
)

# A process that builds the cache through build_once. It reports "ready" once its imports
# are done and waits for a line on stdin, so that the test can release both processes into
# build_once at the same moment. The build logs its pid and takes 0.5 s: long enough that
# a second, unlocked build would start before the first one had renamed its result.
CHILD = textwrap.dedent("""
    import os, sys, time
    from pathlib import Path
    from beobot_drake.vision_artifacts import build_once

    directory, log = Path(sys.argv[1]), Path(sys.argv[2])

    def load(d):
        f = d / "value.txt"
        return f.read_text() if f.exists() else None

    def build(staging):
        with open(log, "a") as f:
            f.write(f"{os.getpid()}\\n")
        time.sleep(0.5)
        (staging / "value.txt").write_text(str(os.getpid()))

    print("ready", flush=True)
    sys.stdin.readline()
    print(build_once(directory, load, build), flush=True)
""")


def _load(directory: Path) -> str | None:
    f = directory / "value.txt"
    return f.read_text() if f.exists() else None


def _builder(value: str, calls: list[Path]):
    def build(staging: Path) -> None:
        calls.append(staging)
        (staging / "value.txt").write_text(value)
    return build


def _leftovers(directory: Path) -> list[str]:
    """What sits beside ``directory`` apart from it and its lock file."""
    return sorted(p.name for p in directory.parent.iterdir()
                  if p not in (directory, lock_path(directory)))


def test_two_processes_asking_at_once_build_once(tmp_path: Path) -> None:
    directory, log = tmp_path / "cache" / "0123abcd", tmp_path / "builds.log"
    children = [subprocess.Popen([sys.executable, "-c", CHILD, str(directory), str(log)],
                                 stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
                for _ in range(2)]
    try:
        for child in children:
            assert child.stdout.readline().strip() == "ready"
        for child in children:
            child.stdin.write("go\n")
            child.stdin.flush()
        results = [child.communicate(timeout=60)[0].strip() for child in children]
    finally:
        for child in children:
            if child.poll() is None:
                child.kill()
    assert [c.returncode for c in children] == [0, 0]
    builders = log.read_text().split()
    assert len(builders) == 1, f"built {len(builders)} times"
    # The waiting process loaded what the other one built.
    assert results == [builders[0], builders[0]]
    assert _load(directory) == builders[0]
    assert _leftovers(directory) == []


def test_a_complete_directory_is_loaded_without_building(tmp_path: Path) -> None:
    directory, calls = tmp_path / "key", []
    assert build_once(directory, _load, _builder("a", calls)) == "a"
    assert build_once(directory, _load, _builder("b", calls)) == "a"
    assert len(calls) == 1 and calls[0] != directory  # built in a staging directory


def test_a_failed_build_leaves_nothing_and_the_next_call_builds(tmp_path: Path) -> None:
    directory = tmp_path / "key"

    def fail(staging: Path) -> None:
        (staging / "value.txt").write_text("half")
        raise KeyboardInterrupt  # a user's Ctrl-C in the middle of training

    with pytest.raises(KeyboardInterrupt):
        build_once(directory, _load, fail)
    assert not directory.exists() and _leftovers(directory) == []
    calls: list[Path] = []
    assert build_once(directory, _load, _builder("a", calls)) == "a" and len(calls) == 1


def test_rebuild_replaces_a_set_and_stale_staging_is_removed(tmp_path: Path) -> None:
    directory, calls = tmp_path / "key", []
    build_once(directory, _load, _builder("a", calls))
    (directory / "old_only.txt").write_text("from the old set")
    killed = tmp_path / ".key.partial-killed"  # staging of a build that was killed
    killed.mkdir()
    assert build_once(directory, _load, _builder("b", calls), rebuild=True) == "b"
    assert sorted(os.listdir(directory)) == ["value.txt"]
    assert _leftovers(directory) == []


def test_an_incomplete_directory_is_rebuilt(tmp_path: Path) -> None:
    # A set written in place by an older version and cut short: load finds nothing there.
    directory, calls = tmp_path / "key", []
    directory.mkdir()
    (directory / "segment_classifier.npz").write_bytes(b"")
    assert build_once(directory, _load, _builder("a", calls)) == "a"
    assert sorted(os.listdir(directory)) == ["value.txt"]


def _tiny_set(directory: Path) -> None:
    """A real (tiny) classifier and landmark database saved by ``save_artifacts``."""
    import numpy as np

    from beobot_drake.perception.landmark_database import _from_rows
    from beobot_drake.perception.segment_classifier import (
        GIST_DIM,
        SegmentClassifierConfig,
        train,
    )

    rng = np.random.default_rng(0)
    gists = rng.normal(size=(40, GIST_DIM))
    classifier = train(gists, ["A"] * 20 + ["B"] * 20, SegmentClassifierConfig(pca_dims=4), rng)
    frames = SimpleNamespace(route="A", segment_ids=(), s=np.zeros(0), poses=np.zeros((0, 3)))
    landmarks = _from_rows(frames, [], [], [])  # an empty database: the file is what counts
    save_artifacts(directory, classifier, landmarks, {"frames": 40})


def test_a_truncated_artifact_is_named_and_trained_anew(tmp_path: Path, capsys) -> None:
    directory = tmp_path / "set"
    _tiny_set(directory)
    assert load_artifacts(directory) is not None
    landmarks = directory / LANDMARKS_FILE
    landmarks.write_bytes(landmarks.read_bytes()[:100])
    with pytest.raises(UnusableSet, match=f"{landmarks}: does not match the checksum"):
        load_artifacts(directory)
    built: list[Path] = []
    found = build_once(directory, load_artifacts,
                       lambda staging: (built.append(staging), _tiny_set(staging)))
    assert found is not None and len(built) == 1
    assert f"vision artifacts: {landmarks}: does not match" in capsys.readouterr().err


def test_an_unreadable_artifact_without_checksums_is_named(tmp_path: Path) -> None:
    # A set cached before the manifest held checksums.
    directory = tmp_path / "set"
    _tiny_set(directory)
    manifest = directory / MANIFEST_FILE
    manifest.write_text(json.dumps({"frames": 40}))
    (directory / LANDMARKS_FILE).write_bytes(b"PK\x03\x04 truncated")
    with pytest.raises(UnusableSet, match=f"{directory / LANDMARKS_FILE}: unreadable"):
        load_artifacts(directory)
