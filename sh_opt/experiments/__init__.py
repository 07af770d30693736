"""The paper's experiments in one call each: ``paper-sizes``, ``paper-envs``, ``robot-lab``.

Each writes, under its output folder, the result rows (``results.parquet``; robot-lab:
``results_walk.parquet`` and ``results_direct.parquet``), the tables
(``tables/*.csv``), the PNG figures (``figures/``) and ``summary.md``, which sets our numbers
beside the paper's reported findings. ``quick=True`` runs small parameters for CI. The batch
parts resume: run the same experiment into the same folder again and finished rows are kept.

>>> from sh_opt.experiments import EXPERIMENTS
>>> sorted(EXPERIMENTS)
['paper-envs', 'paper-sizes', 'robot-lab']
"""

from __future__ import annotations

import os
from collections.abc import Callable

from . import paper_envs, paper_sizes, robot_lab
from ._common import ExperimentResult, RunOptions

__all__ = ["EXPERIMENTS", "ExperimentResult", "RunOptions", "run"]

EXPERIMENTS: dict[str, Callable[..., ExperimentResult]] = {
    "paper-sizes": paper_sizes.run,
    "paper-envs": paper_envs.run,
    "robot-lab": robot_lab.run,
}


def run(name: str, out: str | os.PathLike[str], **options) -> ExperimentResult:
    """Run experiment ``name`` into the folder ``out``; ``options`` are :class:`RunOptions`.

    Raises
    ------
    KeyError
        For an unknown experiment (the message lists the known ones).
    """
    if name not in EXPERIMENTS:
        raise KeyError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    return EXPERIMENTS[name](out, RunOptions(**options))
