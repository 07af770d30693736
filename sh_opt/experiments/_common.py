"""Shared pieces of the experiments: settings, output files, Markdown, the policy list."""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from .._io import atomic_write
from ..policies.base import available

__all__ = [
    "RunOptions",
    "ExperimentResult",
    "PAPER_POLICIES",
    "paper_policies",
    "write_table",
    "markdown_table",
    "fmt",
    "fmt_p",
    "wide",
    "bar_with_ci",
]

#: The paper's algorithms that sh_opt implements (DQN is not among them), plus the
#: closed-loop Bayes-optimal policy, in the order the tables list them.
PAPER_POLICIES = (
    "offline-optimal",
    "optimal",
    "bayes-open-loop",
    "prob-prox",
    "proximity",
    "probability",
    "salesman",
)


def paper_policies() -> list[str]:
    """:data:`PAPER_POLICIES` that are registered in this installation."""
    known = set(available())
    return [p for p in PAPER_POLICIES if p in known]


@dataclass(frozen=True)
class RunOptions:
    """How an experiment runs (not what it computes: that is fixed per experiment and ``quick``).

    Attributes
    ----------
    quick
        Small parameters for CI (minutes become seconds).
    jobs, executor, scheduler
        Passed to :func:`sh_opt.run_batch` (:meth:`batch_config`).
    method
        ``"auto"`` (exact expected costs where they fit; the default) or ``"monte-carlo"`` (the
        paper's own procedure: the mean of the simulated hunts).
    seed
        Base seed of the instance generator and of the simulations.
    progress
        Progress bars on stderr.
    dqn
        ``paper-envs`` only: also train and evaluate the paper's two DQN variants on each
        environment (``dqn`` = DQN+Map, ``dqn-nomap`` = DQN; needs the ``sh_opt[dqn]`` extra).
        With the paper's training budget this takes minutes per network; ``quick`` shrinks it.
    """

    quick: bool = False
    jobs: int = 1
    executor: str = "local"
    scheduler: str | None = None
    method: str = "auto"
    seed: int = 0
    progress: bool = False
    dqn: bool = False

    def batch_config(self, out: Path, **settings: Any):
        """The :class:`~sh_opt.batch.BatchConfig` of a batch part writing ``out``."""
        from ..batch.config import BatchConfig

        return BatchConfig(method=self.method, seed=self.seed, jobs=self.jobs,
                           executor=self.executor, scheduler=self.scheduler,
                           progress=self.progress, out=out, **settings)


@dataclass
class ExperimentResult:
    """What an experiment wrote: the summary, the tables (also as frames) and the figures."""

    name: str
    out: Path
    summary: Path
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: list[Path] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0


class Timer:
    """Wall time since construction."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def fmt(x: Any, digits: int = 4) -> str:
    """A number for a Markdown table (``n/a`` for NaN)."""
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    if isinstance(x, (float, np.floating)):
        if math.isnan(x):
            return "n/a"
        x = x + 0.0  # no "-0"
        if x != 0 and (abs(x) < 1e-3 or abs(x) >= 1e6):
            return f"{x:.{digits - 1}e}"
        return f"{x:.{digits}g}"
    return str(x)


def fmt_p(p: float) -> str:
    """A p-value: ``n/a``, ``<1e-10`` or three significant digits."""
    if p is None or (isinstance(p, float) and math.isnan(p)):
        return "n/a"
    return "<1e-10" if p < 1e-10 else f"{p:.3g}"


def markdown_table(df: pd.DataFrame, index: bool = True) -> str:
    """A GitHub Markdown table of a frame (numbers through :func:`fmt`)."""
    frame = df.reset_index() if index else df
    cols = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join(" --- " for _ in cols) + "|"]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(fmt(v) for v in row) + " |")
    return "\n".join(lines)


def write_table(df: pd.DataFrame, out: Path, name: str) -> Path:
    """Write ``df`` as ``out/tables/<name>.csv`` (atomically); return the path."""
    folder = out / "tables"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.csv"
    atomic_write(path, df.to_csv())
    return path


def wide(table: pd.DataFrame, column: str, policies: Sequence[str]) -> pd.DataFrame:
    """A ``(group, policy)``-indexed table as one row per group, one column per policy."""
    w = table[column].unstack("policy")
    return w[[p for p in policies if p in w.columns]]


def bar_with_ci(labels: Iterable[str], means, low_err, high_err, ylabel: str, title: str, ax=None):
    """Bars with asymmetric error bars on a headless figure (or on ``ax``); returns the axes."""
    from ..analysis.figures import _axes

    ax = _axes(ax)
    labels = list(labels)
    ax.bar(range(len(labels)), means, yerr=[low_err, high_err], capsize=4, color="tab:green",
           alpha=0.8)
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return ax


def write_text(path: Path, text: str) -> Path:
    """Write a text file atomically."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, text)
    return path


def out_dir(out: str | os.PathLike[str]) -> Path:
    """The output folder, created if needed."""
    path = Path(out)
    path.mkdir(parents=True, exist_ok=True)
    return path
