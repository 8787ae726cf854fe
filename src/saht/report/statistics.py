"""The statistics of a sweep report: mean ± sd over seeds, Welch's unequal-variance t-tests
between learners, and the bootstrap confidence band of a mean over seeds."""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats


__all__ = ["confidence_band", "error_summary", "welch_tests"]


def error_summary(final: pd.DataFrame, value: str = "mean_error", by: str | None = None) -> pd.DataFrame:
    """Mean, sample standard deviation (ddof 1) and number of seeds of ``value`` (default: the
    final error), per env × group (learner and its parameters) × subspace (× ``by``, e.g.
    ``"episode"``)."""
    keys = ["env", "learner", "group", "subspace", *([by] if by else [])]
    grouped = final.groupby(keys, sort=False)[value]
    return grouped.agg(mean="mean", sd=lambda v: v.std(ddof=1), n="count").reset_index()


def _welch(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    if min(len(a), len(b)) < 2:
        return math.nan, math.nan
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # identical samples: nan
        result = stats.ttest_ind(a, b, equal_var=False)
    return float(result.statistic), float(result.pvalue)


def welch_tests(final: pd.DataFrame, value: str = "mean_error", by: str | None = None) -> pd.DataFrame:
    """Welch's t-test of ``value`` (default: the final error) between every pair of groups
    (learners, or one learner's setups: see :func:`run_groups`), per env × subspace (× ``by``,
    e.g. ``"episode"``).

    Returns:
        Columns ``env, subspace, [by,] learner_a, learner_b, n_a, n_b, t, p``, the groups in
        ``learner_a``/``learner_b`` (``nan`` where a group has fewer than two seeds or both
        samples are constant); ``t < 0`` when ``learner_a``'s values are lower.
    """
    keys = ["env", "subspace", *([by] if by else [])]
    rows = []
    for group_key, group in final.groupby(keys, sort=False):
        samples = {k: g[value].to_numpy() for k, g in group.groupby("group", sort=False)}
        for a, b in itertools.combinations(samples, 2):
            t, p = _welch(samples[a], samples[b])
            rows.append(
                {
                    **dict(zip(keys, group_key, strict=True)),
                    "learner_a": a,
                    "learner_b": b,
                    "n_a": len(samples[a]),
                    "n_b": len(samples[b]),
                    "t": t,
                    "p": p,
                }
            )
    return pd.DataFrame(rows, columns=[*keys, "learner_a", "learner_b", "n_a", "n_b", "t", "p"])


def confidence_band(values: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean over seeds (rows) and its Student-t confidence interval, per column.

    Returns:
        ``(mean, low, high)``; ``low == high == mean`` with a single seed.
    """
    values = np.asarray(values, dtype=float)
    mean = values.mean(axis=0)
    n = values.shape[0]
    if n < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + level / 2, n - 1) * values.std(axis=0, ddof=1) / math.sqrt(n)
    return mean, mean - half, mean + half
