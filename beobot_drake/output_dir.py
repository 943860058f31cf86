"""Run output directories that never look complete when they are not.

A run writes into a hidden staging directory beside the target. Only when
everything is written does ``commit`` move the files into place, with
``summary.json`` last: its presence marks a complete run. A failed run removes
its staging directory and leaves any earlier complete output untouched.
"""

import os
import shutil
import tempfile
from pathlib import Path
from types import TracebackType

COMPLETE_MARKER = "summary.json"


class StagedOutput:
    """Context manager: ``with StagedOutput(out) as stage: write under stage.path``."""

    def __init__(self, target: str | Path) -> None:
        self.target = Path(target)
        self.path: Path | None = None

    def __enter__(self) -> "StagedOutput":
        parent = self.target.resolve().parent
        parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.partial-", dir=parent))
        return self

    def commit(self) -> None:
        """Move every staged file into the target; the marker goes last."""
        assert self.path is not None
        self.target.mkdir(parents=True, exist_ok=True)
        marker = self.target / COMPLETE_MARKER
        if marker.exists():
            marker.unlink()  # the old marker must not vouch for a half-replaced dir
        staged = sorted(p for p in self.path.rglob("*") if p.is_file())
        staged.sort(key=lambda p: p.name == COMPLETE_MARKER)
        for src in staged:
            dst = self.target / src.relative_to(self.path)
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
        shutil.rmtree(self.path, ignore_errors=True)
        self.path = None

    def __exit__(self, exc_type: type | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if self.path is not None:
            shutil.rmtree(self.path, ignore_errors=True)
            self.path = None
