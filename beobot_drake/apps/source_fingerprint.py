"""A fingerprint of the code a run executes, for experiment task keys (DESIGN.md "Experiments").

The package version alone does not change when the code does, so a cache of
runs made by yesterday's brain would answer for today's. The fingerprint
hashes every Python source and every model file (the robot SDF, the campus
spec and topological map) under the package's import paths, in path order.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable
from pathlib import Path

import beobot_drake
import beobot_drake.diagrams
import beobot_drake.models
import beobot_drake.systems

SUFFIXES = (".py", ".yaml", ".sdf")


def source_fingerprint(roots: Iterable[str | Path]) -> str:
    """SHA-256 hex digest of (relative path, bytes) of every ``SUFFIXES`` file under
    ``roots`` (caches and hidden folders left out)."""
    digest = hashlib.sha256()
    for root in sorted({Path(r).resolve() for r in roots}):
        files = sorted(p for p in root.rglob("*") if p.suffix in SUFFIXES and p.is_file()
                       and not any(part.startswith((".", "__pycache__"))
                                   for part in p.relative_to(root).parts))
        for path in files:
            digest.update(f"{root.name}/{path.relative_to(root)}\0".encode())
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()


def package_fingerprint() -> str:
    """``source_fingerprint`` of the imported ``beobot_drake`` package and its mapped
    subpackages (systems, diagrams and models live outside its folder in a checkout)."""
    roots = [*beobot_drake.__path__, *beobot_drake.systems.__path__,
             *beobot_drake.diagrams.__path__, *beobot_drake.models.__path__]
    return source_fingerprint(roots)
