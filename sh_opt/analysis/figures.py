"""Figures from batch results (matplotlib; headless Agg canvases, no global pyplot state).

Each function takes an optional ``ax`` (e.g. from ``plt.subplots()`` in a notebook) and
returns the axes it drew on; without one it draws on a new :class:`matplotlib.figure.Figure`
with an Agg canvas, which :func:`save` writes as a PNG.

Conventions shared by every figure (decided here):

* a policy has one colour in every figure (:func:`~sh_opt.analysis._style.policy_color`);
* axis labels and titles come from the plotted column, with its unit
  (:func:`~sh_opt.analysis._style.quantity`), so a figure of ``gap_to_optimum`` never carries
  the title of a cost figure;
* error bars are 95% Student-t intervals of the mean over the instances of a point, clipped
  at 0 for a quantity that cannot be negative (costs, ratios, times); on a log axis the
  interval is a percentile bootstrap (2,000 resamples, seed 0), which stays inside the data
  and so above 0;
* counts (number of nodes) get integer ticks.
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .._io import atomic_write
from ..stats import mean_ci
from ._style import policy_color, quantity
from .tables import policies_of

__all__ = ["plot_ratio_to_offline", "plot_cost_vs_size", "plot_time_vs_size", "save"]

_BOOTSTRAP = 2000


def _axes(ax, figsize=(6.4, 4.0)):
    if ax is not None:
        return ax
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig.add_subplot()


def point(values: np.ndarray, column: str, log: bool = False) -> tuple[float, float, float]:
    """(mean, lower error, upper error) of the finite values of ``column``, scaled for display.

    The lower limit is clipped at 0 for a non-negative quantity; with ``log`` the interval is
    a percentile bootstrap (inside the data). NaN if there are no finite values.

    >>> m, lo, hi = point(np.array([0.1, 0.1, 5.0]), "expected_cost")
    >>> round(m, 4), round(m - lo, 4)   # the t interval would reach below 0
    (1.7333, 0.0)
    """
    q = quantity(column)
    x = values[np.isfinite(values)] * q.scale
    if x.size == 0:
        return np.nan, np.nan, np.nan
    if log and x.size > 1:
        rng = np.random.default_rng(0)
        means = rng.choice(x, size=(_BOOTSTRAP, x.size), replace=True).mean(axis=1)
        mean = float(x.mean())
        lo, hi = np.percentile(means, [2.5, 97.5])
    else:
        mean, _, _, lo, hi = mean_ci(x)
        if not np.isfinite(lo):
            return mean, 0.0, 0.0
    if q.non_negative:
        lo = max(lo, 0.0)
    return mean, mean - lo, hi - mean


def plot_ratio_to_offline(df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None):
    """Bars: each policy's mean ratio of its expected cost to the offline optimum, with 95% CI.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    names = policies_of(df, policies)
    col = "ratio_to_offline"
    pts = [point(df.loc[df["policy"] == p, col].to_numpy(float), col) for p in names]
    means = [m for m, _, _ in pts]
    err = np.array([[lo for _, lo, _ in pts], [hi for _, _, hi in pts]])
    ax.bar(range(len(names)), means, yerr=err, capsize=4,
           color=[policy_color(p) for p in names], alpha=0.85)
    ax.axhline(1.0, color="black", linewidth=0.8, linestyle="--")
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right")
    ax.set_ylabel(quantity(col).axis)
    tops = [m + h for m, _, h in pts if np.isfinite(m)]
    if tops:  # the bars start near 1: show them and their whole error bars
        lows = [m - lo for m, lo, _ in pts if np.isfinite(m)]
        ax.set_ylim(min(0.95, min(lows) - 0.02), max(tops) * 1.03 + 0.01)
    ax.set_title(f"{quantity(col).label.capitalize()} (mean, 95% CI)")
    return ax


def _by_size(df, value, names, ax, log=False):
    from matplotlib.ticker import MaxNLocator

    for p in names:
        g = df[df["policy"] == p]
        sizes = sorted(g["n_nodes"].unique())
        pts = []
        for n in sizes:
            v = g.loc[g["n_nodes"] == n, value].to_numpy(float)
            if log:  # zero (nothing to decide) cannot be drawn on a log axis
                v = v[v > 0]
            pts.append(point(v, value, log=log))
        means = np.array([m for m, _, _ in pts])
        err = np.array([[lo for _, lo, _ in pts], [hi for _, _, hi in pts]])
        ok = np.isfinite(means)
        if ok.any():
            ax.errorbar(np.array(sizes)[ok], means[ok], yerr=err[:, ok], marker="o", capsize=3,
                        label=p, color=policy_color(p))
    ax.set_xlabel("number of nodes")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel(quantity(value).axis + (", log scale" if log else ""))
    ax.set_title(f"{quantity(value).label.capitalize()} against graph size (mean, 95% CI)")
    ax.legend(fontsize="small")
    return ax


def plot_cost_vs_size(
    df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None, value: str = "expected_cost"
):
    """Lines: each policy's mean ``value`` (default the expected travel cost) against graph
    size, with 95% CI.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    return _by_size(df, value, policies_of(df, policies), ax)


def plot_time_vs_size(
    df: pd.DataFrame, ax=None, policies: Sequence[str] | None = None, value: str = "decision_time_s"
):
    """Lines on a log scale: each policy's mean time (``value``, seconds) against graph size.

    Zero times (nothing to decide) cannot be drawn on a log axis and are left out; the error
    bars are bootstrap intervals (see the module notes), so they stay above zero.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax)
    _by_size(df, value, policies_of(df, policies), ax, log=True)
    ax.set_yscale("log")
    return ax


def save(ax, path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Write the figure of ``ax`` as a PNG, atomically."""
    buf = io.BytesIO()
    ax.figure.savefig(buf, format="png", dpi=dpi)
    atomic_write(path, buf.getvalue())
