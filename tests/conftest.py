"""Fixtures and test ordering shared by every test file.

The campus (spec, topological map, footprint index) is loaded once per test
run, here, rather than in each file: one load per process (per xdist worker
with ``-n``), and one place that says which campus the tests use.

``make test`` runs the files on two xdist workers (``--dist loadfile``, so a
file's module fixtures are built once). A few files take most of the time
(a training drive, rendered drives, lockstep sessions); if one of them starts
last, one worker runs it alone while the other idles. So the files are
ordered longest first, by each test's time in the previous run (kept in
pytest's cache), and xdist hands them out in that order
(``--no-loadscope-reorder``; its default orders by the number of tests).
The order changes only which worker runs a file and when, never a result.
"""

from __future__ import annotations

import pytest

from beobot_drake.scenario_loading import load_scenario
from beobot_drake.world.loaded_world import LoadedWorld, load_world

DURATIONS_KEY = "beobot/test_durations"
_LAST = pytest.StashKey[dict[str, float]]()
_durations: dict[str, float] = {}


@pytest.fixture(scope="session")
def world() -> LoadedWorld:
    """The default scenario's campus. Shared by all tests: do not mutate it."""
    return load_world(load_scenario(None, []).world.campus)


def _file(nodeid: str) -> str:
    return nodeid.split("::", 1)[0]


def _last_durations(config: pytest.Config) -> dict[str, float]:
    """The previous run's time per test: from the controller on an xdist worker, else read
    from the cache once per session."""
    workerinput = getattr(config, "workerinput", None)
    if workerinput is not None:
        return workerinput.get(DURATIONS_KEY, {})
    if _LAST not in config.stash:
        cache = getattr(config, "cache", None)  # None with -p no:cacheprovider
        config.stash[_LAST] = cache.get(DURATIONS_KEY, {}) if cache is not None else {}
    return config.stash[_LAST]


@pytest.hookimpl(optionalhook=True)  # an xdist hook: absent with -p no:xdist
def pytest_configure_node(node) -> None:
    # xdist aborts unless every worker collects the same order. Another pytest session may
    # rewrite the cache while the workers start, so the controller reads it once for all.
    node.workerinput[DURATIONS_KEY] = _last_durations(node.config)


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    last = _last_durations(config)
    if not last:
        return  # first run: collection order
    per_file: dict[str, float] = {}
    for item in items:
        per_file[_file(item.nodeid)] = (per_file.get(_file(item.nodeid), 0.0)
                                        + last.get(item.nodeid, 0.0))
    # A stable sort: each file's tests keep their order and stay together.
    items.sort(key=lambda item: -per_file[_file(item.nodeid)])


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    # Under xdist the controller receives every worker's reports too: it records them all.
    # Setup counts: a module fixture's cost is part of its file's time.
    _durations[report.nodeid] = _durations.get(report.nodeid, 0.0) + report.duration


def pytest_sessionfinish(session: pytest.Session) -> None:
    cache = getattr(session.config, "cache", None)
    if cache is None or hasattr(session.config, "workerinput") or not _durations:
        return  # an xdist worker: the controller saves
    # Merged, so that running one file does not forget the others' times.
    cache.set(DURATIONS_KEY, {**cache.get(DURATIONS_KEY, {}), **_durations})
