"""Exact expected-cost search: exact policy evaluation (and the Bayes-optimal solver).

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix([[0, 1], [1, 0]], {"mug": {"1": 1.0}})
>>> sh_opt.evaluate(inst, "proximity").expected_cost
1.0
"""

from .bound import BoundResult, bound
from .evaluate import METHODS, EnumerationTooLarge, Evaluation, evaluate
from .solve import PolicyTable, SearchConfig, SolveResult, SolveStatus, solve

__all__ = [
    "BoundResult", "bound", "Evaluation", "EnumerationTooLarge", "METHODS",
    "PolicyTable", "SearchConfig", "SolveResult", "SolveStatus", "evaluate", "solve",
]
