"""The robot and campus models, shipped as package data (``beobot_drake.models``).

``models/`` is installed as the ``beobot_drake.models`` package (pyproject's
package-dir), so an installed wheel reads the same files as a checkout.
"""

from importlib.resources import files
from pathlib import Path


def model_path(*parts: str) -> Path:
    """The file or directory ``parts`` under ``models/`` (e.g. ``"beobot2.sdf"``)."""
    root = files(__name__)
    # Drake's parsers and the renderer need a file on disk, not a zip member.
    if not isinstance(root, Path):
        raise RuntimeError(f"beobot_drake.models is not on disk ({root!r}): install the "
                           "package unzipped")
    return root.joinpath(*parts)
