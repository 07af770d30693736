"""Performance profiles (Dolan & Moré, Math. Programming 91, 2002) of policies over instances.

For every instance ``p`` and policy ``s`` let ``t[p, s]`` be the policy's value on it (by
default its expected cost; smaller is better) and ``r[p, s] = t[p, s] / min_s t[p, s]`` its
ratio to the best policy on that instance. The profile of ``s`` is the fraction of instances
on which it is within a factor ``tau`` of the best,
``rho_s(tau) = |{p : r[p, s] <= tau}| / |P|``: ``rho_s(1)`` is how often ``s`` is (one of) the
best, and the height at large ``tau`` how often it finished at all. A failed or missing row
counts as ``r = inf`` (never reached), Dolan and Moré's convention, so every policy is judged
on the same set of instances. Instances on which every policy failed are left out.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from ._style import policy_color, quantity
from .figures import _axes, policies_of

__all__ = ["performance_ratios", "performance_profile", "plot_performance_profile"]


def _key(df: pd.DataFrame) -> list[str]:
    ident = "instance_hash" if "instance_hash" in df.columns else "instance"
    return [ident, "seed"] if "seed" in df.columns else [ident]


def performance_ratios(
    df: pd.DataFrame, value: str = "expected_cost", policies: Sequence[str] | None = None
) -> pd.DataFrame:
    """The ratios ``r[p, s]``: one row per instance (and seed), one column per policy.

    A value of 0 on an instance where the best is 0 gives ratio 1 (both are best).

    >>> df = pd.DataFrame({"instance": ["a", "a", "b", "b"], "policy": ["x", "y", "x", "y"],
    ...                    "expected_cost": [2.0, 3.0, 5.0, 4.0], "status": "feasible"})
    >>> performance_ratios(df).round(3).to_dict("list")
    {'x': [1.0, 1.25], 'y': [1.5, 1.0]}
    """
    names = policies_of(df, policies)
    rows = df[df["policy"].isin(names)].copy()
    vals = rows[value].astype(float).where(rows["status"].astype(str) != "failed")
    rows = rows.assign(_v=vals)
    wide = rows.pivot_table(index=_key(df), columns="policy", values="_v", aggfunc="first",
                            dropna=False).reindex(columns=names)
    wide = wide.where(np.isfinite(wide), np.inf)
    best = wide.min(axis=1)
    wide = wide[np.isfinite(best)]
    best = best[np.isfinite(best)]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = wide.div(best, axis=0)
    both_zero = wide.eq(0).to_numpy() & (best.to_numpy()[:, None] == 0)
    ratios = ratios.mask(both_zero, 1.0).fillna(np.inf)
    ratios.columns.name = None
    return ratios


def performance_profile(
    df: pd.DataFrame,
    value: str = "expected_cost",
    policies: Sequence[str] | None = None,
    taus: Sequence[float] | None = None,
) -> pd.DataFrame:
    """``rho_s(tau)`` on a grid of ``tau``: index ``tau``, one column per policy.

    Parameters
    ----------
    taus
        The grid (default: every distinct finite ratio, and 1), so the step function is exact.
    """
    r = performance_ratios(df, value, policies)
    if taus is None:
        finite = r.to_numpy()[np.isfinite(r.to_numpy())]
        taus = np.unique(np.concatenate([[1.0], finite]))
    taus = np.asarray(taus, dtype=float)
    prof = {s: [(r[s] <= t).mean() if len(r) else np.nan for t in taus] for s in r.columns}
    return pd.DataFrame(prof, index=pd.Index(taus, name="tau"))


def plot_performance_profile(
    df: pd.DataFrame,
    ax=None,
    value: str = "expected_cost",
    policies: Sequence[str] | None = None,
    log2: bool = False,
):
    """Step lines ``rho_s(tau)``, one per policy, on the instances of ``df``.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    prof = performance_profile(df, value, policies)
    tau_max = float(prof.index.max()) if len(prof) else 1.0
    right = max(tau_max * 1.05, 1.01)
    for s in prof.columns:
        x = np.append(prof.index.to_numpy(), right)
        y = np.append(prof[s].to_numpy(), prof[s].to_numpy()[-1] if len(prof) else np.nan)
        ax.step(x, y, where="post", label=s, color=policy_color(s))
    if log2:
        ax.set_xscale("log", base=2)
    ax.set_xlim(1.0, right)
    ax.set_ylim(0.0, 1.02)
    n = len(performance_ratios(df, value, policies))
    ax.set_xlabel(f"tau: {quantity(value).label} within a factor tau of the best")
    ax.set_ylabel(f"fraction of the {n} instances")
    ax.set_title(f"Performance profile of the {quantity(value).label}")
    ax.legend(fontsize="small", loc="lower right")
    return ax
