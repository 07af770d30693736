"""The fixed result schema of a batch run: one row per instance content x policy x seed.

``sh_opt.run_batch`` and ``sh-opt batch`` both return exactly these columns, in this order,
with these dtypes. Costs are in the instance's own travel-cost units; the names are those of
``formulations/vocabulary.md``.

=================== ========= ==================================================================
column              dtype     meaning
=================== ========= ==================================================================
instance            string    a label: the file path as given (or the name of an in-memory
                              instance). Not the key: the same content under another path is
                              the same row (the first label it was computed under is kept)
instance_hash       string    SHA-256 (hex) of the instance's canonical form: ``to_dict()``
                              without its ``name``, as JSON with sorted keys and no spaces. With
                              ``policy`` and ``seed`` it keys the row; every other setting that
                              changes a number (method, n_hunts, movement, time limit, state
                              limit, bound, each policy's ``get_params()``) is fixed per results
                              file (``.<out>.run.json``; a run with others is refused). A file
                              whose content changed is recomputed and its old rows replaced
n_nodes             int64     number of nodes
support_size        int64     nodes with positive prior probability for some object
n_objects           int64     number of objects
policy              string    registry name of the policy
method              string    ``"exact"`` (expected cost by enumeration, no sampling noise) or
                              ``"monte-carlo"`` (mean over simulated hunts)
n_hunts             int64     simulated hunts behind ``expected_cost``: the run's ``n_hunts`` for
                              a monte-carlo row, 0 for an exact row
expected_cost       float64   expected travel cost of the policy (exact, or the sample mean)
ci95_low            float64   95% confidence interval of ``expected_cost`` (both equal to it when
ci95_high           float64   the method is exact)
lower_bound         float64   best lower bound on the Bayes-optimal expected cost that the run
                              computed (the largest of those below; NaN with ``bound="none"``
                              and no solver)
bound_method        string    which bound ``lower_bound`` is: ``"offline"`` (the expected
                              perfect-information optimum, enumerated exactly: certified),
                              ``"offline-sampled"`` (its sample mean over the run's hunts, or
                              over the hunts done within the time limit: an estimate, so a gap
                              to it can be negative), ``"solver"`` (the exact solver's certified
                              bound, or its proved optimum), or the stand-alone bound's own
                              method name (:func:`sh_opt.exact.bound`); missing without a bound
bound_time_s        float64   wall time of the instance's bounds (offline and stand-alone; the
                              solver's time is in the ``optimal`` row's ``runtime_s``), seconds
optimum             float64   the Bayes-optimal expected cost where the solver proved it, else NaN
gap_to_optimum      float64   ``expected_cost / optimum - 1`` (NaN without an optimum; a gap
                              within a relative 1e-9, rounding noise, is stored as 0); exact
                              when ``method`` is exact, an estimate for monte-carlo rows
gap_to_lower_bound  float64   ``expected_cost / lower_bound - 1`` (likewise; exact only when both
                              ``expected_cost`` and ``lower_bound`` are)
ratio_to_offline    float64   ``expected_cost`` over the expected offline optimum (the paper's
                              ratio; 1 for ``offline-optimal``; NaN if the run computed no
                              offline optimum)
decision_time_s     float64   mean wall time of one decision of the policy, in seconds
runtime_s           float64   wall time to prepare the policy on the instance (for ``optimal``
                              the exact solve) and evaluate it, in seconds
status              string    a :class:`sh_opt.SolveStatus` value describing **this row**: on the
                              ``optimal`` policy's row the solver's ``"optimal"``,
                              ``"time-limit"``, ``"state-limit"`` or ``"memory-limit"``; on any
                              other policy's computed row ``"feasible"``; ``"failed"`` where the
                              policy, the instance or the worker failed (numbers NaN, the reason
                              reported). Whether the instance's optimum is known is ``optimum``
seed                int64     the run's base seed (each task's stream is derived from it and the
                              instance's content, so results do not depend on execution order
                              or on the file's path)
sh_opt_version      string    version of sh_opt that computed the row
=================== ========= ==================================================================

A policy that declares in ``prepare`` that it does not fit an instance (``bayes-open-loop``
with more candidate nodes than its ``max_nodes``) gets no row: it is reported as skipped, not
as failed (see :mod:`sh_opt.batch.runner`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import pandas as pd

from ..status import SolveStatus

__all__ = ["COLUMNS", "DTYPES", "KEY", "STATUSES", "METHODS", "BOUND_METHODS", "empty_frame",
           "to_frame", "check", "record_problem"]

DTYPES: dict[str, str] = {
    "instance": "string",
    "instance_hash": "string",
    "n_nodes": "int64",
    "support_size": "int64",
    "n_objects": "int64",
    "policy": "string",
    "method": "string",
    "n_hunts": "int64",
    "expected_cost": "float64",
    "ci95_low": "float64",
    "ci95_high": "float64",
    "lower_bound": "float64",
    "bound_method": "string",
    "bound_time_s": "float64",
    "optimum": "float64",
    "gap_to_optimum": "float64",
    "gap_to_lower_bound": "float64",
    "ratio_to_offline": "float64",
    "decision_time_s": "float64",
    "runtime_s": "float64",
    "status": "string",
    "seed": "int64",
    "sh_opt_version": "string",
}
"""Column -> pandas dtype, in the fixed column order."""

COLUMNS: tuple[str, ...] = tuple(DTYPES)
"""The result columns, in order."""

KEY: tuple[str, ...] = ("instance_hash", "policy", "seed")
"""Columns that identify a row within a results file (a resumed run skips stored keys)."""

METHODS = ("exact", "monte-carlo")
STATUSES: tuple[str, ...] = (
    SolveStatus.OPTIMAL, SolveStatus.TIME_LIMIT, SolveStatus.STATE_LIMIT,
    SolveStatus.MEMORY_LIMIT, SolveStatus.FEASIBLE, SolveStatus.FAILED,
)
"""The values ``status`` may take (all :class:`~sh_opt.status.SolveStatus` values)."""
#: Named bounds; a stand-alone bound may add its own method name.
BOUND_METHODS = ("offline", "offline-sampled", "solver")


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
        elif t == "string":
            # a StrEnum member is a str; store its plain value
            df[c] = df[c].map(lambda v: v.value if isinstance(v, SolveStatus) else v)
            df[c] = df[c].astype(t)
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
    ok = df["status"] != SolveStatus.FAILED
    low, mid, high = (df.loc[ok, c].to_numpy() for c in ("ci95_low", "expected_cost", "ci95_high"))
    if np.any(low > mid + 1e-9 * np.abs(mid)) or np.any(high < mid - 1e-9 * np.abs(mid)):
        raise ValueError("some rows have expected_cost outside [ci95_low, ci95_high]")
    return df


def record_problem(record: Any) -> str | None:
    """What is wrong with one stored row (a journal record), or ``None`` if nothing is.

    A row is a mapping with exactly the schema's columns; strings (or null) in string columns,
    integers in integer columns, numbers (or null) in float columns; a known ``status``.

    >>> record_problem({"instance": "a"}) is not None
    True
    """
    if not isinstance(record, Mapping):
        return f"a row is a {type(record).__name__}, not an object"
    missing = [c for c in COLUMNS if c not in record]
    extra = [c for c in record if c not in DTYPES]
    if missing or extra:
        return f"row keys: missing {missing or 'none'}, unknown {extra or 'none'}"
    for c, t in DTYPES.items():
        v = record[c]
        if t == "string":
            ok = v is None or isinstance(v, str)
            if c in ("instance", "instance_hash", "policy", "status") and v is None:
                ok = False
        elif t == "int64":
            ok = isinstance(v, int) and not isinstance(v, bool)
        else:
            ok = v is None or (isinstance(v, (int, float)) and not isinstance(v, bool))
        if not ok:
            return f"column {c!r} holds {v!r} ({type(v).__name__}), expected {t}"
    if record["status"] not in STATUSES:
        return f"column 'status' holds {record['status']!r}; expected one of {list(STATUSES)}"
    if record["method"] not in METHODS:
        return f"column 'method' holds {record['method']!r}; expected one of {list(METHODS)}"
    return None
