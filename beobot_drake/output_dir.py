"""Run output directories that never look complete when they are not.

A run writes into a hidden staging directory on the target's file system:
inside the target when it exists (it may be a mount point), beside it when it
does not. Only when everything is written does ``commit`` move the files into
place, with ``summary.json`` last: its presence marks a complete run. A failed
run removes its staging directory and leaves any earlier complete output
untouched. A committed run replaces the previous run in the target: the files
the previous run listed in its manifest and this run did not write are
removed, so no old frames or charts sit beside a new summary; files that no
run wrote are left alone. The manifest records each file's size, so a reader
can tell a file cut after the run (``file_completeness``).

The target is checked when the ``StagedOutput`` is made, so a command can
refuse a bad ``--out`` before a long run instead of after it.
"""

import json
import os
import shutil
import tempfile
from pathlib import Path
from types import TracebackType

COMPLETE_MARKER = "summary.json"
# The committed run's files: {"files": {relative path: bytes}} (hidden: not a result).
MANIFEST = ".run_manifest.json"


class OutputDirError(ValueError):
    """An output directory that a run cannot be committed to."""


def check_target(target: Path) -> None:
    """Raise ``OutputDirError`` unless ``target`` is, or can be made, a writable directory."""
    if target.exists() and not target.is_dir():
        raise OutputDirError(f"output directory {target}: exists and is not a directory; "
                             "give another --out or remove the file")
    existing = next(p for p in (target, *target.parents) if p.exists())
    if not existing.is_dir():
        raise OutputDirError(f"output directory {target}: {existing} is a file, not a "
                             "directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputDirError(f"output directory {target}: {existing} is not writable")


class StagedOutput:
    """Context manager: ``with StagedOutput(out) as stage: write under stage.path``."""

    def __init__(self, target: str | Path) -> None:
        self.target = Path(target).absolute()
        check_target(self.target)
        self.path: Path | None = None

    def __enter__(self) -> "StagedOutput":
        check_target(self.target)  # it may have changed since __init__
        if self.target.is_dir():
            home = self.target
        else:
            home = self.target.parent
            home.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.partial-", dir=home))
        return self

    def commit(self) -> None:
        """Move every staged file into the target and drop the previous run's leftovers;
        the marker goes last."""
        assert self.path is not None
        self.target.mkdir(parents=True, exist_ok=True)
        marker = self.target / COMPLETE_MARKER
        if marker.exists():
            marker.unlink()  # the old marker must not vouch for a half-replaced dir
        previous = set(_read_manifest(self.target))
        staged = sorted(p for p in self.path.rglob("*") if p.is_file())
        sizes = {p.relative_to(self.path).as_posix(): p.stat().st_size for p in staged}
        staged_marker = self.path / COMPLETE_MARKER
        for src in staged:
            if src != staged_marker:
                self._move(src)
        _remove_stale(self.target, previous - set(sizes))
        (self.target / MANIFEST).write_text(json.dumps({"files": sizes}, indent=1,
                                                       sort_keys=True) + "\n")
        if staged_marker.exists():
            self._move(staged_marker)
        shutil.rmtree(self.path, ignore_errors=True)
        self.path = None

    def _move(self, src: Path) -> None:
        dst = self.target / src.relative_to(self.path)
        dst.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dst)

    def __exit__(self, exc_type: type | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None


def _read_manifest(target: Path) -> dict[str, int]:
    """{relative path: bytes} of the run committed to ``target``; {} if none is readable."""
    try:
        files = json.loads((target / MANIFEST).read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return files if isinstance(files, dict) else {}


def file_completeness(path: str | Path) -> str | None:
    """None if ``path``, a file at the top of a run directory, is whole as its run wrote it;
    else one line saying why it may not be."""
    path = Path(path)
    if not (path.parent / MANIFEST).is_file():
        return (f"{path}: no {MANIFEST} beside it, so whether it is complete is unknown (a "
                "run that did not finish, or one written before run manifests)")
    expected = _read_manifest(path.parent).get(path.name)
    if expected is None:
        return f"{path}: not among the files its run directory's {MANIFEST} lists"
    if not (path.parent / COMPLETE_MARKER).is_file():
        return f"{path}: its run did not finish committing (no {COMPLETE_MARKER})"
    size = path.stat().st_size
    if size != expected:
        return (f"{path}: incomplete: {size} of the {expected} bytes its run wrote (cut or "
                "changed since)")
    return None


def _remove_stale(target: Path, names: set[str]) -> None:
    """Remove the files ``names`` (relative to ``target``) and the folders they leave empty."""
    root = target.resolve()
    for name in sorted(names):
        path = (target / name).resolve()
        if root not in path.parents or not path.is_file():
            continue  # a manifest edited by hand must not delete outside the target
        path.unlink()
        for folder in path.parents:
            if folder == root or any(folder.iterdir()):
                break
            folder.rmdir()
