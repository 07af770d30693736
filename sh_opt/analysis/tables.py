"""Tables from batch results: loading, instance families, gap tables and paired tests.

Every function takes the tidy frame of :func:`sh_opt.run_batch` (or of a results file read by
:func:`load`) and returns a tidy frame. Confidence intervals are Student-t intervals over the
instances of a group (:func:`sh_opt.stats.mean_ci`); paired tests pair two policies on the
same instance (and seed), which is what a batch run gives: every policy of a task is
evaluated on the same instance, with the same hunts when it is simulated.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Callable, Iterable, Sequence
from itertools import combinations
from pathlib import PurePosixPath

import numpy as np
import pandas as pd
from scipy import stats as _st

from ..batch.schema import to_frame
from ..batch.store import read_results
from ..stats import adjust_pvalues, cohens_dz, mean_ci, paired_difference

__all__ = [
    "load",
    "family_of",
    "with_family",
    "gap_table",
    "size_table",
    "paired_tests",
    "policies_of",
    "GAP_COLUMNS",
    "PAIRED_COLUMNS",
]

GAP_COLUMNS = ("n", "failed", "mean", "ci95_low", "ci95_high", "median", "max")
"""Value columns of :func:`gap_table` and :func:`size_table`."""

PAIRED_COLUMNS = (
    "group", "policy_a", "policy_b", "value", "n_pairs", "mean_diff", "ci95_low", "ci95_high",
    "effect_size", "t_stat", "p_value", "p_adjusted", "wilcoxon_p", "significant",
)
"""Columns of :func:`paired_tests` (differences are ``policy_a - policy_b``)."""

_TRAILING_ID = re.compile(r"([-_.]?(s|seed|trial|t)?\d+)$", re.IGNORECASE)


def load(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]]) -> pd.DataFrame:
    """Read one or more results files (``.parquet`` / ``.csv``) into one schema frame."""
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    frames = [read_results(p) for p in paths]
    if not frames:
        raise ValueError("no results file given")
    return to_frame(pd.concat(frames, ignore_index=True))


def family_of(instance: str) -> str:
    """The family of an instance id: its file stem without the trailing seed or number.

    >>> family_of("instances/generated/paper-n08-s3.json")
    'paper-n08'
    >>> family_of("lab")
    'lab'
    """
    stem = PurePosixPath(str(instance)).name
    for ext in (".json", ".dat", ".tpp"):
        if stem.lower().endswith(ext):
            stem = stem[: -len(ext)]
    base = _TRAILING_ID.sub("", stem)
    return base or stem


def with_family(
    df: pd.DataFrame, rule: Callable[[str], str] | str | None = None
) -> pd.DataFrame:
    """A copy of ``df`` with a ``family`` column.

    Parameters
    ----------
    df
        Batch results.
    rule
        ``None``: :func:`family_of`; ``"folder"``: the instance's parent folder; ``"size"``:
        ``"n<nodes>"``; or a function of the instance id.
    """
    out = df.copy()
    if rule is None:
        out["family"] = out["instance"].map(family_of)
    elif rule == "folder":
        out["family"] = out["instance"].map(lambda s: PurePosixPath(str(s)).parent.name or ".")
    elif rule == "size":
        out["family"] = "n" + out["n_nodes"].astype(str).str.zfill(2)
    elif callable(rule):
        out["family"] = out["instance"].map(rule)
    else:
        raise ValueError(
            f"unknown family rule {rule!r}; expected None, 'folder', 'size' or a function"
        )
    out["family"] = out["family"].astype("string")
    return out


def policies_of(df: pd.DataFrame, policies: Sequence[str] | None) -> list[str]:
    """The policies to draw: ``policies`` (each must be in ``df``) or all, in order of
    appearance.

    Raises
    ------
    ValueError
        For a policy name that has no row in ``df`` (a typo would draw an empty figure).
    """
    present = list(dict.fromkeys(df["policy"]))
    if policies is None:
        return present
    names = [policies] if isinstance(policies, str) else list(policies)
    unknown = [p for p in names if p not in present]
    if unknown:
        raise ValueError(
            f"unknown policy {', '.join(map(repr, unknown))}; the results have: "
            f"{', '.join(present) or '(no rows)'}"
        )
    return names


def _describe(values: np.ndarray, failed: int) -> tuple:
    x = values[np.isfinite(values)]
    if x.size == 0:
        return (0, failed, *([np.nan] * 5))
    mean, _, _, lo, hi = mean_ci(x)
    return (int(x.size), failed, mean, lo, hi, float(np.median(x)), float(x.max()))


def gap_table(
    df: pd.DataFrame,
    value: str = "gap_to_lower_bound",
    by: str | Sequence[str] = "family",
    family: Callable[[str], str] | str | None = None,
) -> pd.DataFrame:
    """Mean, 95% CI, median and maximum of a gap (or any numeric column) per group and policy.

    Parameters
    ----------
    df
        Batch results.
    value
        The column to describe: ``gap_to_lower_bound`` (default), ``gap_to_optimum``,
        ``ratio_to_offline``, ``expected_cost``, ``decision_time_s`` ...
    by
        Grouping column(s) before ``policy``; ``"family"`` is added by :func:`with_family`.
        ``"policy"`` may be named or not: it is always the last index level, once.
    family
        The family rule (see :func:`with_family`), if ``by`` uses ``family``.

    Returns
    -------
    pandas.DataFrame
        Index ``(*by, policy)``, columns :data:`GAP_COLUMNS`; ``n`` counts the instances with a
        finite value, ``failed`` the rows with status ``failed``. Policies keep their order.
    """
    by = [by] if isinstance(by, str) else list(by)
    by = [b for b in dict.fromkeys(by) if b != "policy"]  # policy is always the last level
    if value not in df.columns:
        raise ValueError(f"unknown column {value!r}; the results have: {', '.join(df.columns)}")
    if "family" in by and "family" not in df.columns:
        df = with_family(df, family)
    rows, index = [], []
    order = list(dict.fromkeys(df["policy"]))
    for key, g in df.groupby(by, sort=True):
        key = key if isinstance(key, tuple) else (key,)
        for policy in order:
            h = g[g["policy"] == policy]
            if h.empty:
                continue
            failed = int((h["status"] == "failed").sum())
            rows.append(_describe(h[value].to_numpy(dtype=float), failed))
            index.append((*key, policy))
    idx = pd.MultiIndex.from_tuples(index, names=[*by, "policy"])
    return pd.DataFrame(rows, index=idx, columns=list(GAP_COLUMNS))


def size_table(df: pd.DataFrame, value: str = "expected_cost") -> pd.DataFrame:
    """:func:`gap_table` by graph size: one row per ``n_nodes`` and policy."""
    return gap_table(df, value=value, by="n_nodes")


def _pairs(df: pd.DataFrame, value: str, a: str, b: str) -> tuple[np.ndarray, np.ndarray]:
    # rows pair on what was solved: the content hash where the results have it (a path is
    # only a label), else the instance id
    key = ["instance_hash" if "instance_hash" in df.columns else "instance", "seed"]
    wide = df[df["policy"].isin([a, b])].pivot_table(
        index=key, columns="policy", values=value, aggfunc="first"
    )
    if a not in wide or b not in wide:
        return np.array([]), np.array([])
    wide = wide[[a, b]].dropna()
    wide = wide[np.isfinite(wide[a]) & np.isfinite(wide[b])]
    return wide[a].to_numpy(float), wide[b].to_numpy(float)


def paired_tests(
    df: pd.DataFrame,
    value: str = "expected_cost",
    by: str | None = None,
    policies: Sequence[str] | None = None,
    baseline: str | None = None,
    alpha: float = 0.05,
    family: Callable[[str], str] | str | None = None,
    correction: str = "holm",
) -> pd.DataFrame:
    """Paired t-tests (``scipy.stats.ttest_rel``) and Wilcoxon signed-rank tests between
    policies, pairing their values on the same instance and seed.

    Parameters
    ----------
    df
        Batch results.
    value
        The paired quantity (default ``expected_cost``; ``ratio_to_offline`` is another).
    by
        A grouping column (``"n_nodes"``, ``"family"`` ...) to test within each group, or
        ``None`` for one test over all instances (``group`` is then ``"all"``).
    policies
        The policies to compare (default: all, in order of appearance).
    baseline
        Compare every policy with this one only, instead of every pair.
    alpha
        Level of the ``significant`` column (``p_adjusted < alpha``).
    correction
        Multiple-comparison correction of the t-test p-values over every test of the call
        (all groups and pairs together): ``"holm"`` (default, family-wise error rate),
        ``"bh"`` (Benjamini-Hochberg, false discovery rate) or ``"none"``; see
        :func:`sh_opt.stats.adjust_pvalues`.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`PAIRED_COLUMNS`: ``effect_size`` is Cohen's d_z (mean difference over
        the standard deviation of the differences), ``p_value`` the raw t-test p-value,
        ``p_adjusted`` the corrected one. When every difference is 0 the tests are
        undefined: ``t_stat`` and the p-values are NaN and ``significant`` is False.

    Raises
    ------
    ValueError
        For a policy (or baseline) that has no row in ``df``, or an unknown column.
    """
    if by == "family" and "family" not in df.columns:
        df = with_family(df, family)
    if value not in df.columns:
        raise ValueError(f"unknown column {value!r}; the results have: {', '.join(df.columns)}")
    adjust_pvalues([], correction)  # an unknown correction is refused before any work
    names = policies_of(df, policies)
    if baseline is not None:
        policies_of(df, [baseline])
        pairs = [(p, baseline) for p in names if p != baseline]
    else:
        pairs = list(combinations(names, 2))
    groups = [("all", df)] if by is None else list(df.groupby(by, sort=True))
    rows = []
    for group, g in groups:
        for a, b in pairs:
            xa, xb = _pairs(g, value, a, b)
            d = xa - xb
            if d.size == 0:
                continue
            mean, lo, hi, t, p = paired_difference(xa, xb)
            w = np.nan
            if np.isfinite(p):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)
                    w = float(_st.wilcoxon(d, zero_method="zsplit").pvalue)
            rows.append([group, a, b, value, int(d.size), mean, lo, hi, cohens_dz(xa, xb), t, p,
                         np.nan, w, False])
    out = pd.DataFrame(rows, columns=list(PAIRED_COLUMNS))
    if len(out):
        out["p_adjusted"] = adjust_pvalues(out["p_value"].to_numpy(float), correction)
        out["significant"] = (out["p_adjusted"] < alpha).fillna(False).astype(bool)
    return out
