"""The sweep grid: every combination of the ``--set key=v1,v2,...`` lists x seeds.

A ``--set`` with one value is a constant overlay for every run; one with
several values is an axis. Several axes make a full grid (itertools.product,
axes in command-line order), so ``--set a=1,2 --set b=x,y`` runs 4 points.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

from beobot_drake.experiments.protocol import evaluation_seeds
from beobot_drake.experiments.task import TaskSpec
from beobot_drake.experiments.value_lists import ValueListError, split_key_values

STUDY_SWEEP = "sweep"


@dataclass(frozen=True)
class SweepAxis:
    """One swept key and its values (YAML text, as typed)."""

    key: str
    values: tuple[str, ...]


def parse_sweep(items: list[str]) -> tuple[list[SweepAxis], list[str]]:
    """``--set`` items -> (axes with two or more values, constant overlays)."""
    axes: list[SweepAxis] = []
    constants: list[str] = []
    seen: set[str] = set()
    for item in items:
        key, values = split_key_values(item)
        if key in seen:
            raise ValueListError(f"--set {item!r}: key {key!r} is given twice; "
                                 "list all its values in one --set")
        seen.add(key)
        if len(set(values)) != len(values):
            raise ValueListError(f"--set {item!r}: a value is listed twice")
        if len(values) == 1:
            constants.append(f"{key}={values[0]}")
        else:
            axes.append(SweepAxis(key, tuple(values)))
    return axes, constants


def label_value(text: str) -> str | float:
    """A swept value as a plot coordinate: a number when it reads as one, else the text."""
    try:
        return float(text)
    except ValueError:
        return text


def sweep_specs(axes: list[SweepAxis], n_seeds: int, base_overlays: list[str],
                base_labels: dict | None = None) -> list[TaskSpec]:
    """One spec per grid point and seed; ``base_overlays`` (route, duration, ...) apply first."""
    seeds = evaluation_seeds(n_seeds)
    specs: list[TaskSpec] = []
    points = itertools.product(*(a.values for a in axes)) if axes else [()]
    for point in points:
        labels = {"study": STUDY_SWEEP, **(base_labels or {})}
        overlays = list(base_overlays)
        for axis, value in zip(axes, point, strict=True):
            labels[axis.key] = label_value(value)
            overlays.append(f"{axis.key}={value}")
        specs += [TaskSpec(labels=dict(labels), seed=s, overlays=(*overlays, f"random_seed={s}"))
                  for s in seeds]
    return specs
