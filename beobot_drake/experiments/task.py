"""What one experiment run is: a ``TaskSpec`` (labels, seed, overlays) and its ``RunTask``.

A spec says which condition a run belongs to (its labels: study, route,
crowd, driver, swept values) and how its scenario is made (``--set``
overlays, the seed among them). The apps layer resolves a spec into a
``RunTask``: the scenario after overlays as YAML text, its key and its run
folder. That is all a worker receives (DESIGN.md "Experiments": a task sends
the scenario and the seed, not Drake objects).
"""

from __future__ import annotations

from dataclasses import dataclass, field

Label = str | float | int


@dataclass(frozen=True)
class TaskSpec:
    """One run of a protocol or sweep, before its scenario is resolved."""

    labels: dict[str, Label] = field(hash=False)
    seed: int
    # ``--set`` overlays in the order they apply (the seed's is last).
    overlays: tuple[str, ...]


@dataclass(frozen=True)
class RunTask:
    """One run as a worker receives it (plain strings: picklable, portable to a cluster)."""

    key: str
    run_dir: str
    # ``yaml.safe_dump`` of ``scenario_loading.scenario_dict(scenario)`` after overlays.
    scenario_yaml: str
    seed: int


@dataclass(frozen=True)
class TaskOutcome:
    """What became of a run: ``ran`` now, ``cached`` (an earlier summary) or ``failed``."""

    key: str
    status: str
    summary: dict | None = None
    error: str | None = None
    # End-to-end timing chains of the run's trace (``timing.json``), if any.
    timing: dict | None = None
