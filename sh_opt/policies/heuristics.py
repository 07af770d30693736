"""The paper's three heuristics (Section IV, Algorithms 2-4 of the appendix).

Each chooses among the nodes still worth visiting (``p_any > 0``, see
:class:`~sh_opt.belief.Belief`) using the shortest-path cost :math:`e_{n_t, n}` from the
current node and the probability :math:`p_t^n = 1 - \\prod_o (1 - p_{t,o}^n)` of finding at
least one unfound object at :math:`n`.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from .base import Policy, register, select

__all__ = ["Proximity", "Probability", "ProbProx"]


def _view(belief: Belief) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    cand = belief.candidates
    cost = belief.instance.cost[belief.node, cand]
    return cand, cost, belief.p_any[cand]


@register
class Proximity(Policy):
    """Nearest node that may hold an unfound object.

    .. math:: n_{t+1} = \\arg\\min_n \\{ e_{n_t,n} \\mid \\exists o: p_{t,o}^n > 0 \\}

    Ties: higher :math:`p_t^n`, then node order.
    """

    name = "proximity"

    def choose(self, belief: Belief) -> int:
        cand, cost, p = _view(belief)
        return select(cand, cost, -p)


@register
class Probability(Policy):
    """Node with the highest probability of showing at least one unfound object.

    .. math:: n_{t+1} = \\arg\\max_n \\, p_t^n

    Ties: shorter travel cost, then node order.
    """

    name = "probability"

    def choose(self, belief: Belief) -> int:
        cand, cost, p = _view(belief)
        return select(cand, -p, cost)


@register
class ProbProx(Policy):
    """Highest ratio of probability to travel cost.

    .. math:: n_{t+1} = \\arg\\max_n \\, p_t^n / e_{n_t,n}

    A node at zero cost scores :math:`+\\infty`. Ties: shorter travel cost, then node order.
    """

    name = "prob-prox"

    def choose(self, belief: Belief) -> int:
        cand, cost, p = _view(belief)
        with np.errstate(divide="ignore"):
            score = np.where(cost > 0, p / np.where(cost > 0, cost, 1.0), np.inf)
        return select(cand, -score, cost)
