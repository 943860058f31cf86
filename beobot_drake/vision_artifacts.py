"""The trained vision artifacts: gist segment classifier and landmark database (§4.1).

They are built by the training drive (``beobot_drake.apps.training_job``) and
cached under ``localization.training.cache_dir`` in a directory named by a
hash of everything they depend on (``artifacts_key``): the campus files, the
camera's image geometry, and the feature, classifier, landmark and training
configs. Changing any of them builds a new set; an old set is never silently
reused.

Several processes may want the same set at once (two pytest-xdist workers,
``make run`` beside ``make bench``). ``build_once`` lets one of them build it,
under a lock, while the others wait and then load the result; the set is
written into a staging directory and renamed into place, so no one ever reads
half a set.

The manifest records each file's size and SHA-256. A set whose files no
longer match (a truncated copy, a full disk, an edit) or cannot be read is
unusable: ``build_once`` says which file and why on stderr and trains anew.
"""

from __future__ import annotations

import dataclasses
import fcntl
import hashlib
import json
import os
import shutil
import sys
import tempfile
import zipfile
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


# The CameraConfig fields a training frame depends on: the renderer's intrinsics
# (systems/camera.camera_info). The others (enabled, timing, plausibility bounds)
# change when or whether a frame arrives, not what the frame of a pose looks like.
CAMERA_IMAGE_FIELDS = ("width", "height", "fov_deg")


def artifacts_key(scenario: Scenario, world: LoadedWorld) -> str:
    """A hash of the campus files and of every setting the trained artifacts depend on.

    Only what changes a trained file enters: the camera's image geometry, and the
    feature, classifier, landmark and training configs without their ``timing``
    records (when a module runs never changes what it learns, so timing what-ifs and
    ``beobot deploy``'s measured latencies reuse one trained set) and without the
    cache's own location.
    """
    h = hashlib.sha256()
    for f in sorted(p for p in world.campus_path.parent.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(world.campus_path.parent)).encode())
        h.update(f.read_bytes())
    loc = scenario.localization
    camera = {name: getattr(scenario.station.camera, name) for name in CAMERA_IMAGE_FIELDS}
    training = dataclasses.replace(loc.training, cache_dir="")
    for fields in (camera, *(dataclasses.asdict(part) for part in
                             (loc.features, loc.segments, loc.landmarks, training))):
        h.update(json.dumps(_without_timing(fields), sort_keys=True, default=str).encode())
    return h.hexdigest()[:16]


def _without_timing(fields: object) -> object:
    """``fields`` without its ``timing`` records."""
    if isinstance(fields, dict):
        return {k: _without_timing(v) for k, v in fields.items() if k != "timing"}
    return fields


def artifacts_dir(scenario: Scenario, world: LoadedWorld) -> Path:
    return Path(scenario.localization.training.cache_dir).expanduser() / artifacts_key(
        scenario, world)


class UnusableSet(Exception):
    """A cached set that ``load`` cannot use (changed, truncated, unreadable): build anew."""


def load_artifacts(directory: Path) -> VisionArtifacts | None:
    """The artifacts in ``directory``, or None if it holds no complete set.

    Raises ``UnusableSet`` naming the file when a file does not match the manifest's
    checksum or cannot be read.
    """
    manifest = directory / MANIFEST_FILE
    if not manifest.exists():
        return None
    try:
        files = json.loads(manifest.read_text()).get("files", {})
    except (ValueError, AttributeError) as err:
        raise UnusableSet(f"{manifest}: not a manifest ({err})") from None
    for name, expected in files.items():
        if _file_record(directory / name) != expected:
            raise UnusableSet(f"{directory / name}: does not match the checksum recorded "
                              "at training (truncated or changed)")
    path = directory / CLASSIFIER_FILE
    try:
        classifier = SegmentClassifier.load(path)
        path = directory / LANDMARKS_FILE
        landmarks = LandmarkDatabase.load(path)
    except (ValueError, OSError, EOFError, KeyError, zipfile.BadZipFile) as err:
        raise UnusableSet(f"{path}: unreadable ({type(err).__name__}: {err})") from None
    return VisionArtifacts(classifier, landmarks, directory)


def _file_record(path: Path) -> dict | None:
    """Size and SHA-256 of ``path`` (None if missing), as the manifest records them."""
    if not path.is_file():
        return None
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"bytes": path.stat().st_size, "sha256": h.hexdigest()}


def save_artifacts(directory: Path, classifier: SegmentClassifier,
                   landmarks: LandmarkDatabase, manifest: dict) -> VisionArtifacts:
    """Write both files, then the manifest with their checksums last, so a killed run
    leaves no half set."""
    directory.mkdir(parents=True, exist_ok=True)
    classifier.save(directory / CLASSIFIER_FILE)
    landmarks.save(directory / LANDMARKS_FILE)
    files = {name: _file_record(directory / name) for name in (CLASSIFIER_FILE, LANDMARKS_FILE)}
    (directory / MANIFEST_FILE).write_text(json.dumps(manifest | {"files": files}, indent=2,
                                                      sort_keys=True))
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
    leaves no partial set under the real name. A set ``load`` finds unusable
    (``UnusableSet``) is built anew, saying why on stderr.
    """
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    lock = lock_path(directory)
    unusable: list[str] = []
    if not rebuild:
        with _flock(lock, fcntl.LOCK_SH):
            found = _look(directory, load, unusable)
        if found is not None:
            return found
    # flock cannot upgrade a shared lock atomically: another process may build between the
    # two locks, hence the second look once the exclusive lock is held.
    with _flock(lock, fcntl.LOCK_EX):
        if not rebuild:
            found = _look(directory, load, unusable)
            if found is not None:
                return found
        if unusable:
            print(f"vision artifacts: {unusable[-1]}; building them anew", file=sys.stderr)
        _remove_stale_staging(directory)
        staging = Path(tempfile.mkdtemp(prefix=f".{directory.name}.partial-",
                                        dir=directory.parent))
        try:
            build(staging)
            _replace_directory(staging, directory)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
        found = _look(directory, load, unusable)
    if found is None:
        raise RuntimeError(f"{directory}: built, but nothing could be loaded from it"
                           + (f": {unusable[-1]}" if unusable else ""))
    return found


def _look(directory: Path, load: Callable[[Path], T | None], unusable: list[str]) -> T | None:
    """``load(directory)``; an ``UnusableSet`` is None, its reason kept in ``unusable``."""
    try:
        return load(directory)
    except UnusableSet as err:
        unusable.append(str(err))
        return None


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
