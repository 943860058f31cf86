"""Small Markdown helpers for the reports: tables and median [CI] cells."""

from __future__ import annotations

import math

from beobot_drake.experiments.statistics import MedianCI, TestResult


def table(header: list[str], rows: list[list[str]]) -> str:
    """A GitHub-flavoured Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def number(x: float | None, digits: int = 2) -> str:
    if x is None or not math.isfinite(float(x)):
        return "n/a"
    return f"{float(x):.{digits}f}"


def ci_cell(ci: MedianCI, digits: int = 2) -> str:
    """``median [low, high] (n)``; ``n/a`` without data."""
    if ci.n == 0:
        return "n/a"
    return (f"{number(ci.median, digits)} [{number(ci.low, digits)}, "
            f"{number(ci.high, digits)}] (n={ci.n})")


def p_value(p: float) -> str:
    if not math.isfinite(p):
        return "n/a"
    return f"{p:.3g}"


def test_cell(t: TestResult) -> str:
    """``p = ... (statistic ..., n ...)`` or why the test was not run."""
    if not math.isfinite(t.p):
        return f"not run: {t.note} (n={t.n})"
    return f"p = {p_value(t.p)} (statistic {t.statistic:.3g}, n={t.n})"
