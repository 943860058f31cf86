"""Statistics of the experiment report against hand computations on small fixed tables."""

import math

import numpy as np
import pytest
from scipy import stats

from beobot_drake.experiments.statistics import (
    friedman_routes,
    median_ci,
    ranksum,
    wilcoxon_crowd,
)

ROUTES = ("LIBR", "PROF", "ATHL")


def test_median_ci_is_the_median_with_a_reproducible_bootstrap():
    values = [0.9, 0.4, 0.7, None, math.nan, 1.5, 0.5]
    ci = median_ci(values)
    assert ci.n == 5 and ci.median == 0.7
    assert 0.4 <= ci.low <= 0.7 <= ci.high <= 1.5
    assert median_ci(values) == ci  # seeded generator
    # By hand: a bootstrap median of 5 values is one of the values, so are the CI ends.
    assert ci.low in (0.4, 0.5, 0.7) and ci.high in (0.7, 0.9, 1.5)
    one = median_ci([2.0])
    assert (one.median, one.low, one.high, one.n) == (2.0, 2.0, 2.0, 1)
    assert median_ci([]).n == 0 and math.isnan(median_ci([]).median)


def test_friedman_across_routes_matches_the_hand_formula():
    # 4 blocks (crowd, seed) x 3 routes, no ties within a block.
    table = {("low", 1): (1.0, 2.0, 3.0), ("low", 2): (1.5, 2.5, 0.5),
             ("high", 1): (2.0, 3.0, 1.0), ("high", 2): (1.0, 3.0, 2.0)}
    rows = [{"route": r, "crowd": c, "driver": "autonomous", "seed": s, "m": v}
            for (c, s), vals in table.items() for r, v in zip(ROUTES, vals, strict=True)]
    rows.append({"route": "LIBR", "crowd": "low", "driver": "autonomous", "seed": 3, "m": 9.0})
    res = friedman_routes(rows, "m", ROUTES)
    # ranks per block: (1,2,3), (2,3,1), (2,3,1), (1,3,2) -> rank sums 6, 11, 7
    b, k = 4, 3
    chi2 = 12.0 / (b * k * (k + 1)) * (6 ** 2 + 11 ** 2 + 7 ** 2) - 3 * b * (k + 1)
    assert chi2 == pytest.approx(3.5)
    assert res.n == 4  # the incomplete block (seed 3) is left out
    assert res.statistic == pytest.approx(chi2)
    assert res.p == pytest.approx(stats.chi2.sf(chi2, k - 1))


def test_wilcoxon_between_crowds_is_paired_on_route_driver_seed():
    low = {("LIBR", 1): 1.0, ("LIBR", 2): 2.0, ("PROF", 1): 3.0, ("PROF", 2): 4.0,
           ("ATHL", 1): 5.0}
    diffs = {("LIBR", 1): 1.0, ("LIBR", 2): -2.0, ("PROF", 1): 3.0, ("PROF", 2): 4.0,
             ("ATHL", 1): 5.0}
    rows = []
    for (route, seed), v in low.items():
        rows.append({"route": route, "crowd": "low", "driver": "manual", "seed": seed, "m": v})
        rows.append({"route": route, "crowd": "high", "driver": "manual", "seed": seed,
                     "m": v - diffs[(route, seed)]})
    rows.append({"route": "ATHL", "crowd": "high", "driver": "manual", "seed": 9, "m": 0.0})
    res = wilcoxon_crowd(rows, "m")
    # |d| ranks 1..5, negative rank sum 2 -> statistic min(13, 2) = 2; exact two-sided
    # p = 2 * #{subsets of 1..5 with sum <= 2} / 2^5 = 2 * 3 / 32.
    assert res.n == 5
    assert res.statistic == 2.0
    assert res.p == pytest.approx(6 / 32)


def test_ranksum_matches_the_normal_approximation_by_hand():
    res = ranksum([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    z = (6 - 3 * 7 / 2) / math.sqrt(3 * 3 * 7 / 12)
    assert res.statistic == pytest.approx(z)
    assert res.p == pytest.approx(2 * stats.norm.sf(abs(z)))
    assert res.p == pytest.approx(0.0495, abs=1e-4)


def test_tests_that_cannot_run_say_why():
    rows = [{"route": r, "crowd": "low", "driver": "manual", "seed": 1, "m": 1.0}
            for r in ROUTES]
    assert "2 or more" in friedman_routes(rows, "m", ROUTES).note
    assert wilcoxon_crowd(rows, "m").note == "no paired runs"
    assert np.isnan(ranksum([], [1.0]).p)
