"""Exact deterministic TPP solver: :func:`solve` returns a :class:`TPPResult`.

The MILP and its branch-and-cut loop live in :mod:`sh_opt.tpp._milp` (HiGHS through
``highspy``); this module is the typed front door. See ``formulations/tpp.md``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..status import SolveStatus
from .model import TPPInstance

__all__ = ["SolveStatus", "TPPResult", "solve"]


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"TPPResult.{old} is deprecated; use TPPResult.{new} "
                  "(formulations/vocabulary.md)", DeprecationWarning, stacklevel=3)


@dataclass(frozen=True, repr=False)
class TPPResult:
    """A TPP solution with its certificate (names of ``formulations/vocabulary.md``).

    Attributes
    ----------
    instance : str
        Instance name.
    tour : tuple of int
        Node indices in visiting order, starting at the depot/start; a closed tour returns
        to ``tour[0]`` (the return leg is not repeated), an open path ends at ``tour[-1]``.
    routing_cost, purchase_cost : float
        The two parts of :attr:`cost` (routing under the instance's raw distances).
    lower_bound : float
        A proven lower bound on the optimum (equal to :attr:`cost` when optimal).
    status : SolveStatus
        ``OPTIMAL`` (proven), ``TIME_LIMIT`` (best tour found, certified bound) or
        ``INFEASIBLE`` (:class:`sh_opt.status.SolveStatus`, the one status enum).
    runtime_s : float
        Wall time of the solve, in seconds.
    open : bool
        Open path (scavenger hunt) or closed tour (TPPLIB).
    purchases : dict
        ``{(node, product): units}`` bought (greedy: cheapest visited market first).
    iterations, cuts : int
        HiGHS MILP solves (``tree="highs"``) or nodes of our tree (``tree="ours"``), and
        cuts added (every family).
    history : tuple of (float, float)
        ``(seconds, cost)`` each time the incumbent improved: strictly decreasing costs,
        the last one equal to :attr:`cost` (the incumbent never gets worse).
    cut_counts : dict
        Cuts added per family (``link``, ``gsec``, ``conn``, ``cover``).
    """

    instance: str
    tour: tuple[int, ...]
    routing_cost: float
    purchase_cost: float
    lower_bound: float
    status: SolveStatus
    runtime_s: float
    open: bool = False
    purchases: dict[tuple[int, int], int] = field(default_factory=dict)
    iterations: int = 0
    cuts: int = 0
    history: tuple[tuple[float, float], ...] = ()
    cut_counts: dict[str, int] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.runtime_s >= 0:
            raise ValueError(f"runtime_s {self.runtime_s!r} < 0 not understood")
        if self.status != SolveStatus.INFEASIBLE and self.lower_bound > self.cost + 1e-6:
            raise ValueError(f"lower bound {self.lower_bound} exceeds the cost {self.cost}")

    @property
    def cost(self) -> float:
        """Routing plus purchase cost."""
        return self.routing_cost + self.purchase_cost

    @property
    def objective(self) -> float:
        """Deprecated alias of :attr:`cost` (kept for one release)."""
        _deprecated("objective", "cost")
        return self.cost

    @property
    def solve_time_s(self) -> float:
        """Deprecated alias of :attr:`runtime_s` (kept for one release)."""
        _deprecated("solve_time_s", "runtime_s")
        return self.runtime_s

    @property
    def gap(self) -> float:
        """Relative gap ``(cost - lower_bound) / cost`` (0 when optimal)."""
        if not math.isfinite(self.cost) or self.cost == 0:
            return 0.0 if self.cost == self.lower_bound else math.inf
        return max(0.0, (self.cost - self.lower_bound) / abs(self.cost))

    def __repr__(self) -> str:
        return (f"TPPResult({self.instance!r}, status={self.status.value}, cost={self.cost:g}, "
                f"lower_bound={self.lower_bound:g}, visits={len(self.tour)}, "
                f"runtime_s={self.runtime_s:.3g})")

    def to_dict(self) -> dict[str, Any]:
        """Plain structure for JSON (nodes 0-based as ``tour``, 1-based TPPLIB ids as
        ``tour_ids``); NaN/inf (an infeasible instance) become ``None``."""

        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return {
            "instance": self.instance,
            "status": self.status.value,
            "cost": num(self.cost),
            "lower_bound": num(self.lower_bound),
            "gap": num(self.gap),
            "routing_cost": num(self.routing_cost),
            "purchase_cost": num(self.purchase_cost),
            "open": self.open,
            "tour": [int(v) for v in self.tour],
            "tour_ids": [int(v) + 1 for v in self.tour],
            "runtime_s": self.runtime_s,
            "iterations": self.iterations,
            "cuts": self.cuts,
            "cut_counts": dict(self.cut_counts),
        }


def _integral(*arrays: np.ndarray) -> bool:
    for a in arrays:
        f = np.asarray(a, dtype=float)
        f = f[np.isfinite(f)]
        if not np.all(f == np.round(f)):
            return False
    return True


def solve(
    tpp: TPPInstance,
    *,
    open_path: bool = False,
    time_limit: float | None = None,
    connectivity: str = "auto",
    tree: str = "auto",
) -> TPPResult:
    """Solve a TPP to proven optimality (or to a time limit, with a certified lower bound).

    Parameters
    ----------
    tpp : TPPInstance
        The instance; routing uses its raw distance matrix :attr:`TPPInstance.dist` (under
        the ``floor`` rule that matrix breaks the triangle inequality; the tour visits each
        node at most once, as in TPPLIB's formulation).
    open_path : bool
        ``False``: closed tour from the depot (TPPLIB). ``True``: open path from the depot
        that ends anywhere (the scavenger hunt).
    time_limit : float, optional
        Seconds; on expiry the best tour found is returned with status ``TIME_LIMIT`` and
        the best proven lower bound.
    connectivity : str
        ``"auto"`` (default): the MILP is interrupted at its first integer point with a
        subtour, which is cut off, and re-solved; ``"cuts"``: the same but each MILP runs to
        its end before the subtours are cut; ``"flow"``: single-commodity flow rows before
        branching so that one MILP solve gives a tour. All exact (``formulations/tpp.md``).
        Used by ``tree="highs"`` only.
    tree : str
        ``"ours"``: after the root cut loop, our own branch-and-cut on the LP (HiGHS solves
        the node LPs, every cut family is separated at every node, :mod:`sh_opt.tpp._bnb`);
        ``"highs"``: HiGHS's MILP on the root relaxation, re-solved after each subtour
        (``connectivity``); ``"auto"`` (default): ours up to 60 nodes; above, after the
        root loop, ours where the root gap is below 1.5% (the small-gap rule) or above 9%
        (the hard-gap rule: purchase connectivity cuts, then our tree, best bound first),
        HiGHS's MILP in between. All exact; measured in ``formulations/tpp.md``.

    Returns
    -------
    TPPResult

    Examples
    --------
    >>> from sh_opt.tpp import read_tpp, solve
    >>> res = solve(read_tpp("/work/shared/tpplib/EEuclideo.50.50.2.tpp"))  # doctest: +SKIP
    >>> res.cost, res.status.value  # doctest: +SKIP
    (1070.0, 'optimal')
    """
    from ._milp import solve_arrays

    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit={time_limit!r} not understood; expected > 0 seconds")
    integral = _integral(tpp.dist, tpp.price)
    raw = solve_arrays(tpp.dist, tpp.depot, tpp.price, tpp.quantity, tpp.demand,
                       open_path=open_path, time_limit=time_limit, integral=integral,
                       connectivity=connectivity, tree=tree)
    extra = dict(history=tuple(raw.history), cut_counts=dict(raw.cut_counts))
    if raw.status == "INFEASIBLE" or not raw.route:
        return TPPResult(tpp.name, (), math.nan, math.nan, raw.lower_bound,
                         SolveStatus.INFEASIBLE, raw.runtime_s, open_path, {},
                         raw.iterations, raw.cuts, **extra)
    status = SolveStatus.OPTIMAL if raw.status == "OPTIMAL" else SolveStatus.TIME_LIMIT
    route = tuple(int(v) for v in raw.route)
    routing = tpp.tour_cost(route, closed=not open_path)
    purchase = tpp.purchase_cost(route)
    return TPPResult(tpp.name, route, routing, purchase, float(raw.lower_bound), status,
                     raw.runtime_s, open_path, tpp.purchases(route), raw.iterations,
                     raw.cuts, **extra)
