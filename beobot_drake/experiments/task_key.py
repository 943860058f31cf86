"""Task keys: a hash of what a run runs (DESIGN.md "Experiments").

The key covers the scenario after every overlay (``scenario_dict``,
serialized as JSON with sorted keys so field order never matters), the seed
and the project version, which carries a fingerprint of the code
(``apps/source_fingerprint.py``: the package version alone outlives code
changes). Two commands asking for the same run share its folder, so a rerun
or a second study skips what is already done.
"""

from __future__ import annotations

import hashlib
import json

KEY_LENGTH = 16


def task_key(scenario: dict, seed: int, version: str) -> str:
    """Hex digest (``KEY_LENGTH`` characters) of (scenario dict, seed, version)."""
    payload = json.dumps({"scenario": scenario, "seed": int(seed), "version": str(version)},
                         sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()[:KEY_LENGTH]
