"""Fixtures shared by every test file.

The campus (spec, topological map, footprint index) is loaded once per test
run, here, rather than in each file: one load per process (per xdist worker
with ``-n``), and one place that says which campus the tests use.
"""

import pytest

from beobot_drake.config import load_scenario
from beobot_drake.world.loaded_world import LoadedWorld, load_world


@pytest.fixture(scope="session")
def world() -> LoadedWorld:
    """The default scenario's campus. Shared by all tests: do not mutate it."""
    return load_world(load_scenario(None, []).world.campus)
