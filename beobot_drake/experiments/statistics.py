"""Statistics of §4: medians with bootstrap CIs over seeds and the paper's nonparametric tests.

The paper reports medians and box plots and, because its distributions are
not Gaussian, nonparametric tests (§4.1): Friedman across routes, Friedman /
Wilcoxon between crowd levels, and the Wilcoxon rank-sum test of each lateral
offset against 0 m (Fig. 21). Here:

- ``median_ci``: the median over seeds with a 95% percentile-bootstrap CI,
  from a seeded ``numpy.random.Generator`` (the same data give the same CI);
- ``friedman_routes``: ``scipy.stats.friedmanchisquare`` across the routes,
  one block per (crowd, driver, seed) that has a value on every route;
- ``wilcoxon_crowd``: ``scipy.stats.wilcoxon`` signed-rank, low vs high
  crowd, paired on (route, driver, seed);
- ``ranksum``: ``scipy.stats.ranksums`` of two independent samples (the
  lateral study: each offset's samples against 0 m's).

A test that cannot be computed (too few pairs, all differences zero) returns
``p = NaN`` with the reason, never raises.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

BOOTSTRAP_SAMPLES = 2000
CI_LEVEL = 0.95
BOOTSTRAP_SEED = 20140301  # fixed: the report is a function of the runs alone


@dataclass(frozen=True)
class MedianCI:
    median: float
    low: float
    high: float
    n: int


@dataclass(frozen=True)
class TestResult:
    """A test's statistic and p-value over ``n`` blocks/pairs/samples; ``note`` if not run."""

    name: str
    statistic: float
    p: float
    n: int
    note: str = ""


def _finite(values) -> np.ndarray:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    return v[np.isfinite(v)]


def median_ci(values, *, level: float = CI_LEVEL, samples: int = BOOTSTRAP_SAMPLES,
              seed: int = BOOTSTRAP_SEED) -> MedianCI:
    """Median of the finite ``values`` and its percentile-bootstrap CI (NaN when empty)."""
    v = _finite(values)
    if v.size == 0:
        return MedianCI(math.nan, math.nan, math.nan, 0)
    med = float(np.median(v))
    if v.size == 1:
        return MedianCI(med, med, med, 1)
    rng = np.random.default_rng(seed)
    boot = np.median(v[rng.integers(0, v.size, size=(samples, v.size))], axis=1)
    alpha = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(boot, [alpha, 100.0 - alpha])
    return MedianCI(med, float(lo), float(hi), int(v.size))


def friedman_routes(rows: list[dict], metric: str, routes: tuple[str, ...],
                    block_keys: tuple[str, ...] = ("crowd", "driver", "seed")) -> TestResult:
    """Friedman test of ``metric`` across ``routes``, blocks = ``block_keys`` values."""
    table: dict[tuple, dict[str, float]] = {}
    for r in rows:
        value = r.get(metric)
        if value is None or not math.isfinite(float(value)) or r.get("route") not in routes:
            continue
        table.setdefault(tuple(r.get(k) for k in block_keys), {})[r["route"]] = float(value)
    blocks = [b for b in table.values() if all(route in b for route in routes)]
    name = f"Friedman across {', '.join(routes)}"
    if len(routes) < 3:
        return TestResult(name, math.nan, math.nan, len(blocks), "needs 3 or more routes")
    if len(blocks) < 2:
        return TestResult(name, math.nan, math.nan, len(blocks),
                          "needs 2 or more complete blocks")
    columns = [[b[route] for b in blocks] for route in routes]
    if all(len(set(row)) == 1 for row in zip(*columns, strict=True)):
        return TestResult(name, math.nan, math.nan, len(blocks), "all routes tie in every block")
    res = stats.friedmanchisquare(*columns)
    return TestResult(name, float(res.statistic), float(res.pvalue), len(blocks))


def wilcoxon_crowd(rows: list[dict], metric: str,
                   pair_keys: tuple[str, ...] = ("route", "driver", "seed")) -> TestResult:
    """Wilcoxon signed-rank of ``metric``, low vs high crowd, paired on ``pair_keys``."""
    pairs: dict[tuple, dict[str, float]] = {}
    for r in rows:
        value = r.get(metric)
        if value is None or not math.isfinite(float(value)) or r.get("crowd") not in ("low",
                                                                                     "high"):
            continue
        pairs.setdefault(tuple(r.get(k) for k in pair_keys), {})[r["crowd"]] = float(value)
    both = [p for p in pairs.values() if "low" in p and "high" in p]
    name = "Wilcoxon signed-rank, low vs high crowd"
    if not both:
        return TestResult(name, math.nan, math.nan, 0, "no paired runs")
    low = np.array([p["low"] for p in both])
    high = np.array([p["high"] for p in both])
    if np.all(low == high):
        return TestResult(name, math.nan, math.nan, len(both), "every pair ties")
    res = stats.wilcoxon(low, high)
    return TestResult(name, float(res.statistic), float(res.pvalue), len(both))


def ranksum(sample, reference, name: str = "Wilcoxon rank-sum") -> TestResult:
    """``scipy.stats.ranksums`` of ``sample`` against ``reference``."""
    a, b = _finite(sample), _finite(reference)
    if a.size == 0 or b.size == 0:
        return TestResult(name, math.nan, math.nan, int(a.size + b.size), "an empty sample")
    res = stats.ranksums(a, b)
    return TestResult(name, float(res.statistic), float(res.pvalue), int(a.size + b.size))
