"""Fitness of a dashed lane marking along a candidate road line (§3.2.1 line fitness, extended).

The paper keeps a road line when edge runs cover at least half of it
(DESIGN.md "Defaults where the paper is silent": fitness = length of edge
runs of at least 5 px / line length, accepted at 0.5). A dashed marking
covers a quarter to a third of its length (US highways: 3 m dashes, 9 m
gaps), so it never passes, and the lines that do pass are then often a
barrier, a car edge or a shadow. This is not the paper's test; it runs only
with ``road.full.lines.fitness_mode = "dashes"`` and only on lines the
paper's test rejects.

A flat road seen by a pinhole camera puts a ground point at distance
Z = f h / (row - horizon), so ``1 / (row - horizon)`` is proportional to
ground distance, and evenly spaced dashes have evenly spaced starts in it
whatever their distance. The dashes are the edge runs along the line
(``dash_min_px`` samples or more, after closing holes of ``close_px``); their
far ends (the run starts, samples run from the support point down) give
the periods, and a dash clipped by the line's far end gives its period
from its near end instead. With at least ``min_dashes`` dashes whose periods
vary by at most ``max_period_cv``, each dash covers one period:

    fitness = min(1, dashes x period / visible span)

where the visible span runs from the line's bottom to where a dash of the
median length would still be ``dash_min_px`` samples long (farther, dashes
are too short to be seen as runs, so they cannot count against the line).
Without a horizon (NaN) distances stay in image rows.
"""

from __future__ import annotations

import math

import numpy as np

from beobot_drake.perception.road.road_config import DashFitnessConfig


def dash_runs(hits: np.ndarray, close_px: int, min_len: int) -> tuple[np.ndarray, np.ndarray]:
    """(starts, ends) sample indices (ends exclusive) of the runs of ``hits`` (n,) that are
    at least ``min_len`` long once holes of up to ``close_px`` samples are closed."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(hits, np.int8), [0]])))
    starts, ends = edges[0::2], edges[1::2]
    if len(starts) == 0:
        return starts, ends
    # A hole no longer than close_px joins its two runs (a speck of missed edge).
    apart = starts[1:] - ends[:-1] > close_px
    starts = starts[np.concatenate([[True], apart])]
    ends = ends[np.concatenate([apart, [True]])]
    long = ends - starts >= min_len
    return starts[long], ends[long]


def _ground(rows: np.ndarray, horizon_row: float) -> np.ndarray:
    """A quantity proportional to ground distance at image ``rows`` (flat road)."""
    if not math.isfinite(horizon_row):
        return -np.asarray(rows, dtype=float)  # no horizon: image rows, far is up
    return 1.0 / np.maximum(np.asarray(rows, dtype=float) - horizon_row, 1e-3)


def dash_fitness(hits: np.ndarray, rows: np.ndarray, horizon_row: float,
                 config: DashFitnessConfig) -> float:
    """Dashed-marking fitness in [0, 1] of a line sampled at ``rows`` (n,), far end first.

    ``hits`` (n,) says which samples lie on an edge. 0 when fewer than
    ``min_dashes`` dashes are found or their periods are irregular.
    """
    n = len(hits)
    starts, ends = dash_runs(hits, config.close_px, config.dash_min_px)
    if len(starts) < config.min_dashes:
        return 0.0
    g = _ground(rows, horizon_row)
    far, near = g[starts], g[ends - 1]
    periods = far[:-1] - far[1:]
    if starts[0] <= config.close_px:  # the first dash runs past the far end: use near ends
        clipped_bottom = ends[1] >= n - config.close_px
        periods = periods[1:] if clipped_bottom else np.concatenate(
            [[near[0] - near[1]], periods[1:]])
    if len(periods) < config.min_dashes - 1 or not np.all(periods > 0):
        return 0.0
    period = float(np.median(periods))
    if float(np.std(periods)) > config.max_period_cv * float(np.mean(periods)):
        return 0.0
    span = _visible_span(g, rows, horizon_row, float(np.median(far - near)), config)
    if not span > 0:
        return 0.0
    return min(1.0, len(starts) * period / span)


def _visible_span(g: np.ndarray, rows: np.ndarray, horizon_row: float, dash_len: float,
                  config: DashFitnessConfig) -> float:
    """Ground span from the line's bottom to where a ``dash_len`` dash is still seen.

    With g = 1 / (row - horizon), a dash of ground length D at row y spans
    D (y - horizon)^2 rows, so it is at least ``dash_min_px`` samples long
    below y - horizon = sqrt(dash_min_px / (D samples_per_row)).
    """
    bottom, top = float(g[-1]), float(g[0])
    if not math.isfinite(horizon_row) or not dash_len > 0:
        return top - bottom
    row_span = float(rows[-1] - rows[0])
    per_row = (len(rows) - 1) / row_span if row_span > 0 else 1.0
    seen_from = math.sqrt(config.dash_min_px / (dash_len * per_row))
    return min(top, 1.0 / seen_from) - bottom
