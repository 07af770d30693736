"""What every figure shares: one colour per policy, and the label and unit of each quantity.

A policy's colour is a function of its name alone, so it is the same in every figure, whatever
the other policies drawn beside it: the registered policies take fixed colours in a fixed
order, any other name a colour chosen by a stable hash of the name.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

__all__ = ["policy_color", "Quantity", "quantity", "NON_NEGATIVE"]

#: matplotlib's tab10 then the darker half of tab20: distinguishable, colour-blind aware first.
_PALETTE = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf", "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#3182bd",
)
#: Fixed colours for the policies sh_opt ships (the order of the paper's figures first).
_KNOWN = (
    "proximity", "probability", "prob-prox", "salesman", "bayes-open-loop", "optimal",
    "offline-optimal", "dqn", "dqn-nomap", "salesman-replan", "rollout", "mcts",
    "bayes-open-loop-brute", "pouct",
)


def policy_color(name: str) -> str:
    """The colour of a policy in every figure (a hex string).

    >>> policy_color("prob-prox") == policy_color("prob-prox")
    True
    >>> policy_color("proximity") != policy_color("probability")
    True
    """
    if name in _KNOWN:
        return _PALETTE[_KNOWN.index(name) % len(_PALETTE)]
    return _PALETTE[zlib.crc32(name.encode()) % len(_PALETTE)]


@dataclass(frozen=True)
class Quantity:
    """How a results column is named on an axis.

    Attributes
    ----------
    label
        Words for the axis and the title, e.g. ``"expected travel cost"``.
    unit
        Unit shown in brackets (``""`` for a pure number).
    scale
        Factor applied before plotting (100 for a relative gap shown in percent).
    non_negative
        Whether the quantity cannot be negative (its confidence limits are clipped at 0).
    """

    label: str
    unit: str
    scale: float = 1.0
    non_negative: bool = True

    @property
    def axis(self) -> str:
        """Axis label with its unit."""
        return f"{self.label} [{self.unit}]" if self.unit else self.label


_QUANTITIES = {
    "expected_cost": Quantity("expected travel cost", "cost units"),
    "lower_bound": Quantity("lower bound on the optimum", "cost units"),
    "optimum": Quantity("Bayes-optimal expected cost", "cost units"),
    "ratio_to_offline": Quantity("expected cost / offline optimum", ""),
    # an estimated bound (Monte-Carlo) can make a gap slightly negative: not clipped
    "gap_to_optimum": Quantity("gap to the optimum", "%", 100.0, non_negative=False),
    "gap_to_lower_bound": Quantity("gap to the lower bound", "%", 100.0, non_negative=False),
    "decision_time_s": Quantity("time per decision", "s"),
    "runtime_s": Quantity("run time", "s"),
    "solve_time_s": Quantity("run time", "s"),
    "bound_time_s": Quantity("lower-bound time", "s"),
    "cost": Quantity("travel cost", "cost units"),
    "visits": Quantity("moves", "count"),
}

NON_NEGATIVE = frozenset(k for k, q in _QUANTITIES.items() if q.non_negative)


def quantity(column: str) -> Quantity:
    """The :class:`Quantity` of a results column (a plain one, unclipped, for unknown names)."""
    return _QUANTITIES.get(column, Quantity(column.replace("_", " "), "", non_negative=False))
