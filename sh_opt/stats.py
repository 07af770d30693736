"""Statistics of simulated hunts: per-policy summaries and paired comparisons.

Both functions take the tidy DataFrame of :func:`sh_opt.simulate` (columns ``instance``,
``policy``, ``movement``, ``hunt``, ``cost`` at least) and return DataFrames with a fixed
column order. Confidence intervals use Student's t with ``n - 1`` degrees of freedom.
Paired tests rely on common random numbers: the same ``hunt`` number is the same
arrangement for every policy of a run, so the per-hunt differences are paired.
"""

from __future__ import annotations

import math
import warnings
from itertools import combinations

import numpy as np
import pandas as pd
from scipy import stats as _st

__all__ = [
    "SUMMARY_COLUMNS", "PAIRED_COLUMNS", "mean_ci", "summarize", "paired_tests",
    "paired_difference", "adjust_pvalues", "cohens_dz", "P_ADJUST",
]

SUMMARY_COLUMNS = (
    "instance", "policy", "movement", "n_hunts", "mean", "std", "sem", "ci95_low", "ci95_high",
)
"""Column order of :func:`summarize`."""

PAIRED_COLUMNS = (
    "instance", "movement", "policy_a", "policy_b", "n_pairs", "mean_diff",
    "ci95_low", "ci95_high", "t_stat", "p_value",
)
"""Column order of :func:`paired_tests` (differences are ``policy_a - policy_b``)."""

_GROUP = ["instance", "movement"]


def mean_ci(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float, float, float]:
    """Mean, sample standard deviation, standard error and the Student-t interval.

    Parameters
    ----------
    values
        The sample.
    level
        Confidence level of the interval.

    Returns
    -------
    tuple of float
        ``(mean, std, sem, low, high)``; ``std`` uses ``ddof=1``. With a single value the
        spread and the interval are NaN.

    Examples
    --------
    >>> mean_ci(np.array([1.0, 2.0, 3.0]))[:3]
    (2.0, 1.0, 0.5773502691896258)
    """
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        raise ValueError("cannot summarise an empty sample")
    # huge values (costs near the float limit): compute on x / 2^e, exact for a power of two,
    # so that neither the sum nor the squares overflow
    top = float(np.abs(x[np.isfinite(x)]).max(initial=0.0))
    scale = 2.0 ** -math.frexp(top)[1] if top > 2.0**500 else 1.0
    x = x * scale if scale != 1.0 else x
    mean = float(x.mean()) / scale
    if x.size < 2:
        return mean, float("nan"), float("nan"), float("nan"), float("nan")
    std = float(x.std(ddof=1)) / scale
    sem = std / np.sqrt(x.size)
    half = float(_st.t.ppf(0.5 + level / 2, x.size - 1)) * sem
    return mean, std, float(sem), mean - half, mean + half


def summarize(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """One row per instance, movement and policy: the cost's mean and its confidence interval.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`SUMMARY_COLUMNS`, policies in their order of appearance in ``df``.
    """
    rows = []
    for (inst, pol, mov), g in df.groupby(["instance", "policy", "movement"], sort=False):
        mean, std, sem, lo, hi = mean_ci(g["cost"].to_numpy(), level)
        rows.append((inst, pol, mov, len(g), mean, std, sem, lo, hi))
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def paired_tests(df: pd.DataFrame, level: float = 0.95) -> pd.DataFrame:
    """Paired t-tests (``scipy.stats.ttest_rel``) between every two policies of a run.

    Hunts are paired on ``hunt`` (the same arrangement under common random numbers); a pair
    of policies whose hunts do not carry the same arrangement ids is an error.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`PAIRED_COLUMNS`. ``mean_diff`` is the mean of ``cost_a - cost_b`` with its
        Student-t interval. When every difference is 0 the test is undefined and ``t_stat``
        and ``p_value`` are NaN.
    """
    rows = []
    for (inst, mov), g in df.groupby(_GROUP, sort=False):
        by_policy = {
            p: h.set_index("hunt").sort_index() for p, h in g.groupby("policy", sort=False)
        }
        for a, b in combinations(by_policy, 2):
            ha, hb = by_policy[a], by_policy[b]
            if not ha.index.equals(hb.index):
                raise ValueError(f"policies {a!r} and {b!r} were not run on the same hunts")
            if "arrangement" in ha and not np.array_equal(
                ha["arrangement"].to_numpy(), hb["arrangement"].to_numpy()
            ):
                raise ValueError(f"policies {a!r} and {b!r} met different arrangements")
            ca, cb = ha["cost"].to_numpy(float), hb["cost"].to_numpy(float)
            mean, lo, hi, t_stat, p_value = paired_difference(ca, cb, level)
            rows.append((inst, mov, a, b, len(ca), mean, lo, hi, t_stat, p_value))
    return pd.DataFrame(rows, columns=list(PAIRED_COLUMNS))


def paired_difference(
    a: np.ndarray, b: np.ndarray, level: float = 0.95
) -> tuple[float, float, float, float, float]:
    """Mean of ``a - b`` with its Student-t interval, and the paired t-test of ``a`` vs ``b``.

    Returns
    -------
    tuple
        ``(mean_diff, ci_low, ci_high, t_stat, p_value)``; the test is undefined (NaN) with
        fewer than two pairs or when every difference is 0.
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    mean, _, _, lo, hi = mean_ci(a - b, level)
    if a.size < 2 or np.all(a == b):
        return mean, lo, hi, float("nan"), float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = _st.ttest_rel(a, b)
    return mean, lo, hi, float(res.statistic), float(res.pvalue)


P_ADJUST = ("holm", "bh", "none")
"""Multiple-comparison corrections known to :func:`adjust_pvalues`."""


def adjust_pvalues(p: np.ndarray | list[float], method: str = "holm") -> np.ndarray:
    """p-values adjusted for multiple comparisons (NaN entries are left out and stay NaN).

    ``"holm"``: Holm's step-down method (controls the family-wise error rate, any dependence);
    ``"bh"``: Benjamini-Hochberg (controls the false discovery rate, independent or positively
    dependent tests); ``"none"``: unchanged.

    >>> adjust_pvalues([0.01, 0.04, 0.03], "holm").round(3).tolist()
    [0.03, 0.06, 0.06]
    >>> adjust_pvalues([0.01, 0.04, 0.03], "bh").round(3).tolist()
    [0.03, 0.04, 0.04]
    """
    if method not in P_ADJUST:
        raise ValueError(f"unknown correction {method!r}; expected one of {', '.join(P_ADJUST)}")
    p = np.asarray(p, dtype=float)
    out = p.copy()
    ok = np.isfinite(p)
    q = p[ok]
    m = q.size
    if method == "none" or m == 0:
        return out
    order = np.argsort(q, kind="stable")
    ranked = q[order]
    if method == "holm":
        adj = np.maximum.accumulate((m - np.arange(m)) * ranked)
    else:
        adj = np.minimum.accumulate(m / np.arange(m, 0, -1) * ranked[::-1])[::-1]
    res = np.empty(m)
    res[order] = np.minimum(adj, 1.0)
    out[ok] = res
    return out


def cohens_dz(a: np.ndarray, b: np.ndarray) -> float:
    """Effect size of a paired difference: mean of ``a - b`` over its standard deviation
    (Cohen's d_z); NaN with fewer than two pairs or no spread (0 if every difference is 0).

    >>> round(cohens_dz([2.0, 3.0, 5.0], [1.0, 1.0, 1.0]), 4)   # d = 1, 2, 4: (7/3) / sqrt(7/3)
    1.5275
    """
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if d.size < 2:
        return float("nan")
    if np.all(d == 0):
        return 0.0
    sd = float(d.std(ddof=1))
    return float(d.mean() / sd) if sd > 0 else float("nan")
