"""The trained vision artifacts: gist segment classifier and landmark database (§4.1).

They are built by the training drive (``beobot_drake.training_job``) and
cached under ``localization.training.cache_dir`` in a directory named by a
hash of everything they depend on: the campus files, the camera, and the
feature, classifier, landmark and training configs. Changing any of them
builds a new set; an old set is never silently reused.

Several processes may want the same set at once (two pytest-xdist workers,
``make run`` beside ``make bench``). ``build_once`` lets one of them build it,
under a lock, while the others wait and then load the result; the set is
written into a staging directory and renamed into place, so no one ever reads
half a set.
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

from beobot_drake.config import Scenario
from beobot_drake.perception.landmark_database import LandmarkDatabase
from beobot_drake.perception.segment_classifier import SegmentClassifier
from beobot_drake.world.loaded_world import LoadedWorld

CLASSIFIER_FILE = "segment_classifier.npz"
LANDMARKS_FILE = "landmarks.npz"
MANIFEST_FILE = "manifest.json"

T = TypeVar("T")


@dataclass(frozen=True)
class VisionArtifacts:
    classifier: SegmentClassifier
    landmarks: LandmarkDatabase
    directory: Path


def artifacts_key(scenario: Scenario, world: LoadedWorld) -> str:
    """A hash of the campus files and every config the artifacts depend on."""
    h = hashlib.sha256()
    for f in sorted(p for p in world.campus_path.parent.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(world.campus_path.parent)).encode())
        h.update(f.read_bytes())
    loc = scenario.localization
    training = dataclasses.replace(loc.training, cache_dir="")
    for part in (scenario.station.camera, loc.features, loc.segments, loc.landmarks, training):
        fields = _without_timing(dataclasses.asdict(part))
        h.update(json.dumps(fields, sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def _without_timing(fields: object) -> object:
    """``fields`` without its ``timing`` records: when a module runs never changes what it
    learns, so timing what-ifs (camera rate, landmark latency) reuse one trained set."""
    if isinstance(fields, dict):
        return {k: _without_timing(v) for k, v in fields.items() if k != "timing"}
    return fields


def artifacts_dir(scenario: Scenario, world: LoadedWorld) -> Path:
    return Path(scenario.localization.training.cache_dir).expanduser() / artifacts_key(
        scenario, world)


def load_artifacts(directory: Path) -> VisionArtifacts | None:
    """The artifacts in ``directory``, or None if it holds no complete set."""
    if not (directory / MANIFEST_FILE).exists():
        return None
    return VisionArtifacts(SegmentClassifier.load(directory / CLASSIFIER_FILE),
                           LandmarkDatabase.load(directory / LANDMARKS_FILE), directory)


def save_artifacts(directory: Path, classifier: SegmentClassifier,
                   landmarks: LandmarkDatabase, manifest: dict) -> VisionArtifacts:
    """Write both files, then the manifest last, so a killed run leaves no half set."""
    directory.mkdir(parents=True, exist_ok=True)
    classifier.save(directory / CLASSIFIER_FILE)
    landmarks.save(directory / LANDMARKS_FILE)
    (directory / MANIFEST_FILE).write_text(json.dumps(manifest, indent=2, sort_keys=True))
    return VisionArtifacts(classifier, landmarks, directory)


def lock_path(directory: Path) -> Path:
    """The lock file of a cache directory: beside it, so that it exists before the directory
    does and survives the directory's replacement."""
    return directory.with_name(directory.name + ".lock")


@contextmanager
def _flock(path: Path, mode: int) -> Iterator[None]:
    # The lock file is never deleted: unlinking it while another process waits on it would
    # let a third process lock a new file of the same name, and two builds would run.
    with open(path, "a") as f:
        fcntl.flock(f, mode)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def build_once(directory: Path, load: Callable[[Path], T | None],
               build: Callable[[Path], object], *, rebuild: bool = False) -> T:
    """``load(directory)``, after building the directory with ``build(staging)`` if ``load``
    finds nothing there (or always, with ``rebuild``).

    Safe when several processes call it at once for the same ``directory``: the build runs
    under an exclusive ``flock`` on ``lock_path(directory)``, so one process builds and the
    others wait, then load its result. Loads hold a shared lock, so they never see a
    directory being replaced. ``build`` writes into a fresh staging directory beside
    ``directory``, renamed into place only when ``build`` returns: a failed or killed build
    leaves no partial set under the real name.
    """
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    lock = lock_path(directory)
    if not rebuild:
        with _flock(lock, fcntl.LOCK_SH):
            found = load(directory)
        if found is not None:
            return found
    # flock cannot upgrade a shared lock atomically: another process may build between the
    # two locks, hence the second look once the exclusive lock is held.
    with _flock(lock, fcntl.LOCK_EX):
        if not rebuild:
            found = load(directory)
            if found is not None:
                return found
        _remove_stale_staging(directory)
        staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.partial-",
                                        dir=directory.parent))
        try:
            build(staging)
            _replace_directory(staging, directory)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        found = load(directory)
    if found is None:
        raise RuntimeError(f"{directory}: built, but nothing could be loaded from it")
    return found


def _remove_stale_staging(directory: Path) -> None:
    # Builds only run under the exclusive lock, which this process holds: any staging
    # directory left now belongs to a build that was killed.
    for stale in directory.parent.glob(f".{directory.name}.partial-*"):
        shutil.rmtree(stale, ignore_errors=True)


def _replace_directory(staging: Path, directory: Path) -> None:
    """Rename ``staging`` to ``directory``, moving an existing ``directory`` out of the way."""
    if directory.exists():
        # rename(2) replaces an empty directory only: move the old one onto an empty
        # placeholder first, then delete it.
        old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.partial-old-",
                                    dir=directory.parent))
        os.replace(directory, old)
        os.replace(staging, directory)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(staging, directory)
