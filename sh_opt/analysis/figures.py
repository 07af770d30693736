"""Figures from batch results (matplotlib; headless Agg canvases, no global pyplot state).

Each function takes an optional ``ax`` (e.g. from ``plt.subplots()`` in a notebook) and
returns the axes it drew on; without one it draws on a new :class:`matplotlib.figure.Figure`
with an Agg canvas, which :func:`save` writes as a PNG. Error bars are 95% Student-t
confidence intervals over the instances of each point.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .._io import atomic_write
from ..stats import mean_ci

__all__ = ["plot_ratio_to_offline", "plot_cost_vs_size", "plot_time_vs_size", "save"]


def _axes(ax, figsize=(6.4, 4.0)):
    if ax is not None:
        return ax
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def _policies(df: pd.DataFrame, policies: Sequence[str] | None) -> list[str]:
    return list(policies) if policies is not None else list(dict.fromkeys(df["policy"]))


def _point(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, lower error, upper error) of the finite values; NaN if there are none."""
    x = values[np.isfinite(values)]
    if x.size == 0:
        return np.nan, np.nan, np.nan
    mean, _, _, lo, hi = mean_ci(x)
    if not np.isfinite(lo):
        return mean, 0.0, 0.0
    return mean, mean - lo, hi - mean


def plot_ratio_to_offline(df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None):
    """Bars: each policy's mean ratio of its expected cost to the offline optimum, with 95% CI.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    names = _policies(df, policies)
    pts = [_point(df.loc[df["policy"] == p, "ratio_to_offline"].to_numpy(float)) for p in names]
    means = [m for m, _, _ in pts]
    err = np.array([[lo for _, lo, _ in pts], [hi for _, _, hi in pts]])
    ax.bar(range(len(names)), means, yerr=err, capsize=4, color="tab:blue", alpha=0.8)
    ax.axhline(1.0, color="black", linewidth=0.8, linestyle="--")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set_ylabel("expected cost / offline optimum")
    tops = [m + h for m, _, h in pts if np.isfinite(m)]
    if tops:  # the bars start near 1: show them and their whole error bars
        lows = [m - lo for m, lo, _ in pts if np.isfinite(m)]
        ax.set_ylim(min(0.95, min(lows) - 0.02), max(tops) * 1.03 + 0.01)
    ax.set_title("Ratio to the offline optimum (95% CI)")
    return ax


def _by_size(df, value, names, ax, positive=False):
    for p in names:
        g = df[df["policy"] == p]
        sizes = sorted(g["n_nodes"].unique())
        pts = []
        for n in sizes:
            v = g.loc[g["n_nodes"] == n, value].to_numpy(float)
            if positive:
                v = v[v > 0]
            pts.append(_point(v))
        means = np.array([m for m, _, _ in pts])
        err = np.array([[lo for _, lo, _ in pts], [hi for _, _, hi in pts]])
        if positive:  # a lower bar reaching zero cannot be drawn on a log axis: left out
            err[0] = np.where(means - err[0] > 0, err[0], 0.0)
        ok = np.isfinite(means)
        if ok.any():
            ax.errorbar(np.array(sizes)[ok], means[ok], yerr=err[:, ok], marker="o", capsize=3,
                        label=p)
    ax.set_xlabel("number of nodes")
    ax.legend(fontsize="small")
    return ax


def plot_cost_vs_size(
    df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None, value: str = "expected_cost"
):
    """Lines: each policy's mean travel distance (``value``) against graph size, with 95% CI.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    _by_size(df, value, _policies(df, policies), ax)
    ax.set_ylabel("expected travel distance" if value == "expected_cost" else value)
    ax.set_title("Travel distance against graph size")
    return ax


def plot_time_vs_size(
    df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None, value: str = "decision_time_s"
):
    """Lines on a log scale: each policy's mean run time (``value``, seconds) against size.

    Zero times (nothing to decide) cannot be drawn on a log axis and are left out, and so is
    a lower error bar whose confidence limit is not positive.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    _by_size(df, value, _policies(df, policies), ax, positive=True)
    ax.set_yscale("log")
    ax.set_ylabel(f"{value.replace('_s', '')} [s], log scale")
    ax.set_title("Run time against graph size")
    return ax


def save(ax, path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Write the figure of ``ax`` as a PNG, atomically."""
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=dpi)
    atomic_write(path, buf.getvalue())
