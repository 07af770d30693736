"""The fixed result schema of a batch run: one row per instance x policy x seed.

``sh_opt.solve_many`` and ``sh-opt solve`` both return exactly these columns, in this order,
with these dtypes. Costs are in the instance's own travel-cost units.

=================== ========= ==================================================================
column              dtype     meaning
=================== ========= ==================================================================
instance            string    instance identity: the file path as given (or the name of an
                              in-memory instance); with ``policy`` and ``seed`` it keys the row
n_nodes             int64     number of nodes
support_size        int64     nodes with positive prior probability for some object
n_objects           int64     number of objects
policy              string    registry name of the policy
method              string    ``"exact"`` (expected cost by enumeration, no sampling noise) or
                              ``"monte-carlo"`` (mean over simulated hunts)
expected_cost       float64   expected travel cost of the policy (exact, or the sample mean)
ci95_low            float64   95% confidence interval of ``expected_cost`` (both equal to it when
ci95_high           float64   the method is exact)
lower_bound         float64   best lower bound on the Bayes-optimal expected cost: the maximum of
                              the expected offline (perfect-information) optimum and the exact
                              solver's certified bound. The offline optimum is computed once per
                              instance, whatever the row's ``method``: exactly (certified) if
                              the instance has at most 200,000 arrangements and the run's method
                              is not monte-carlo; else, with monte-carlo or auto, as its sample
                              mean on the same ``hunts`` hunts as the policies (an estimate),
                              and with exact not at all (NaN, reported). So an exact row can
                              carry an estimated bound (and a negative gap); the solver's bound,
                              where it is the larger, is always certified. If a covering path
                              of the offline optimum stopped at its limit (not proven), the
                              offline cost is left out of the bound (reported)
optimum             float64   the Bayes-optimal expected cost where the solver proved it, else NaN
gap_to_optimum      float64   ``expected_cost / optimum - 1`` (NaN without an optimum; a gap
                              within a relative 1e-9, rounding noise, is stored as 0); exact
                              when ``method`` is exact, an estimate for monte-carlo rows
gap_to_lower_bound  float64   ``expected_cost / lower_bound - 1`` (likewise; exact only when both
                              ``expected_cost`` and ``lower_bound`` are)
ratio_to_offline    float64   ``expected_cost`` over the expected offline optimum (the paper's
                              ratio; 1 for ``offline-optimal``; exact only when both are)
decision_time_s     float64   mean wall time of one decision of the policy, in seconds
solve_time_s        float64   wall time to prepare the policy on the instance (for ``optimal``
                              the exact solve) and evaluate it, in seconds
status              string    ``"optimal"``: the instance's optimum is proved (``optimum`` is
                              exact; the gaps are as exact as ``expected_cost``);
                              ``"time_limit"``: the solver stopped at its limit, ``optimum`` is
                              NaN and ``lower_bound`` holds its certified bound;
                              ``"state_limit"``, ``"memory_limit"``: the same, at the solver's
                              state or memory limit;
                              ``"not_solved"``: the exact solver was not run (``optimal`` not
                              requested); ``"failed"``: the policy failed here (numbers NaN)
seed                int64     the run's base seed (each task's stream is derived from it and the
                              row's instance, so results do not depend on execution order)
sh_opt_version      string    version of sh_opt that computed the row
=================== ========= ==================================================================
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

__all__ = ["COLUMNS", "DTYPES", "KEY", "STATUSES", "METHODS", "empty_frame", "to_frame", "check"]

DTYPES: dict[str, str] = {
    "instance": "string",
    "n_nodes": "int64",
    "support_size": "int64",
    "n_objects": "int64",
    "policy": "string",
    "method": "string",
    "expected_cost": "float64",
    "ci95_low": "float64",
    "ci95_high": "float64",
    "lower_bound": "float64",
    "optimum": "float64",
    "gap_to_optimum": "float64",
    "gap_to_lower_bound": "float64",
    "ratio_to_offline": "float64",
    "decision_time_s": "float64",
    "solve_time_s": "float64",
    "status": "string",
    "seed": "int64",
    "sh_opt_version": "string",
}
"""Column -> pandas dtype, in the fixed column order."""

COLUMNS: tuple[str, ...] = tuple(DTYPES)
"""The result columns, in order."""

KEY: tuple[str, ...] = ("instance", "policy", "seed")
"""Columns that identify a row (a resumed run skips rows whose key is already stored)."""

METHODS = ("exact", "monte-carlo")
STATUSES = ("optimal", "time_limit", "state_limit", "memory_limit", "not_solved", "failed")


def empty_frame() -> pd.DataFrame:
    """A result frame with no rows and the schema's columns and dtypes."""
    return pd.DataFrame({c: pd.Series(dtype=t) for c, t in DTYPES.items()})


def to_frame(rows: Iterable[Mapping[str, Any]] | pd.DataFrame) -> pd.DataFrame:
    """Rows (dicts or a frame) as a frame with exactly the schema's columns and dtypes.

    Raises
    ------
    ValueError
        If a column is missing or an unknown column is given.
    """
    df = rows.copy() if isinstance(rows, pd.DataFrame) else pd.DataFrame(list(rows))
    if df.empty and len(df.columns) == 0:
        return empty_frame()
    missing = [c for c in COLUMNS if c not in df.columns]
    extra = [c for c in df.columns if c not in DTYPES]
    if missing or extra:
        raise ValueError(
            f"result rows do not match the schema: missing {missing or 'none'}, "
            f"unknown {extra or 'none'}"
        )
    df = df.loc[:, list(COLUMNS)]
    for c, t in DTYPES.items():
        if t == "float64":
            df[c] = pd.to_numeric(df[c], errors="raise").astype("float64")
        else:
            df[c] = df[c].astype(t)
    return df.reset_index(drop=True)


def check(df: pd.DataFrame) -> pd.DataFrame:
    """Validate a result frame (columns, dtypes, allowed values); return it unchanged.

    Raises
    ------
    ValueError
        Naming the column and the offending value.
    """
    if tuple(df.columns) != COLUMNS:
        raise ValueError(f"columns {list(df.columns)} are not the schema's {list(COLUMNS)}")
    for c, t in DTYPES.items():
        if str(df[c].dtype) != t:
            raise ValueError(f"column {c!r} has dtype {df[c].dtype}, expected {t}")
    for col, allowed in (("method", METHODS), ("status", STATUSES)):
        bad = sorted(set(df[col].dropna()) - set(allowed))
        if bad:
            raise ValueError(f"column {col!r} has value {bad[0]!r}; expected one of {allowed}")
    ok = df["status"] != "failed"
    low, mid, high = (df.loc[ok, c].to_numpy() for c in ("ci95_low", "expected_cost", "ci95_high"))
    if np.any(low > mid + 1e-9 * np.abs(mid)) or np.any(high < mid - 1e-9 * np.abs(mid)):
        raise ValueError("some rows have expected_cost outside [ci95_low, ci95_high]")
    return df
