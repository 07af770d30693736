"""Traveling purchaser problems: TPPLIB reader, exact solver, conversion into hunts.

- :class:`TPPInstance`, :func:`read_tpp`: the TPPLIB format, truncated Euclidean distances
  by default (the rule behind the published optima); ``sh_opt.read("X.tpp")`` gives the
  default conversion into a hunt (:func:`to_hunt` with its defaults).
- :func:`solve` -> :class:`TPPResult`: branch-and-cut on HiGHS, closed tour or open path,
  uncapacitated and capacitated; exact, or a certified bound under a time limit.
- :func:`to_hunt`, :func:`rebuild`: documented conversions into scavenger hunts.
- :func:`covering_path`: the offline optimum of a hunt as a zero-price TPP; registered as the
  fallback covering solver of :mod:`sh_opt.routing` (used by ``offline-optimal``).
"""

from .convert import RULES, market_probabilities, rebuild, to_hunt
from .covering import CoveringResult, covering_path
from .generate import random_tpp
from .model import DISTANCE_RULES, TPPInstance, distance_matrix
from .reader import read_tpp
from .solver import SolveStatus, TPPResult, solve

__all__ = [
    "CoveringResult",
    "DISTANCE_RULES",
    "RULES",
    "SolveStatus",
    "TPPInstance",
    "TPPResult",
    "covering_path",
    "distance_matrix",
    "market_probabilities",
    "read_tpp",
    "random_tpp",
    "rebuild",
    "solve",
    "to_hunt",
]


def _register() -> None:
    from ..routing import covering_solvers, register_covering_solver
    from .covering import _routing_solver

    if "tpp-milp" not in covering_solvers():
        register_covering_solver("tpp-milp", _routing_solver, fallback=True)


_register()
