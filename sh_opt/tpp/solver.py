"""Exact deterministic TPP solver: :func:`solve` returns a :class:`TPPResult`.

The MILP and its branch-and-cut loop live in :mod:`sh_opt.tpp._milp` (HiGHS through
``highspy``); this module is the typed front door. See ``formulations/tpp.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from .model import TPPInstance

__all__ = ["SolveStatus", "TPPResult", "solve"]


class SolveStatus(StrEnum):
    """How good a :class:`TPPResult` is."""

    OPTIMAL = "optimal"
    TIME_LIMIT = "time-limit"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True)
class TPPResult:
    """A TPP solution with its certificate.

    Attributes
    ----------
    instance : str
        Instance name.
    tour : tuple of int
        Node indices in visiting order, starting at the depot/start; a closed tour returns
        to ``tour[0]`` (the return leg is not repeated), an open path ends at ``tour[-1]``.
    routing_cost, purchase_cost : float
        The two parts of :attr:`objective` (routing under the instance's raw distances).
    lower_bound : float
        A proven lower bound on the optimum (equal to :attr:`objective` when optimal).
    status : SolveStatus
        ``OPTIMAL`` (proven), ``TIME_LIMIT`` (best tour found, certified bound) or
        ``INFEASIBLE``.
    solve_time_s : float
        Wall time.
    open : bool
        Open path (scavenger hunt) or closed tour (TPPLIB).
    purchases : dict
        ``{(node, product): units}`` bought (greedy: cheapest visited market first).
    iterations, cuts : int
        MILP solves and subtour/linking cuts added.
    """

    instance: str
    tour: tuple[int, ...]
    routing_cost: float
    purchase_cost: float
    lower_bound: float
    status: SolveStatus
    solve_time_s: float
    open: bool = False
    purchases: dict[tuple[int, int], int] = field(default_factory=dict)
    iterations: int = 0
    cuts: int = 0

    def __post_init__(self) -> None:
        if self.solve_time_s < 0:
            raise ValueError(f"solve_time_s {self.solve_time_s!r} < 0 not understood")
        if self.status != SolveStatus.INFEASIBLE and self.lower_bound > self.objective + 1e-6:
            raise ValueError(
                f"lower bound {self.lower_bound} exceeds the objective {self.objective}"
            )

    @property
    def objective(self) -> float:
        """Routing plus purchase cost."""
        return self.routing_cost + self.purchase_cost

    @property
    def gap(self) -> float:
        """Relative gap ``(objective - lower_bound) / objective`` (0 when optimal)."""
        if not math.isfinite(self.objective) or self.objective == 0:
            return 0.0 if self.objective == self.lower_bound else math.inf
        return max(0.0, (self.objective - self.lower_bound) / abs(self.objective))

    def to_dict(self) -> dict[str, Any]:
        """Plain structure for JSON (nodes 1-based as in TPPLIB files, as ``tour_ids``)."""
        return {
            "instance": self.instance,
            "objective": self.objective,
            "lower_bound": self.lower_bound,
            "gap": self.gap,
            "status": self.status.value,
            "routing_cost": self.routing_cost,
            "purchase_cost": self.purchase_cost,
            "open": self.open,
            "tour": [int(v) for v in self.tour],
            "tour_ids": [int(v) + 1 for v in self.tour],
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "cuts": self.cuts,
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
        ``"flow"``: subtour cuts at the root, then single-commodity flow rows so one MILP
        solve gives a tour; ``"cuts"``: subtour cuts only, the MILP re-solved after each
        integer point with a subtour; ``"auto"`` (default): ``cuts`` first, flow rows added
        after the first subtour point. All exact (see ``formulations/tpp.md``).

    Returns
    -------
    TPPResult

    Examples
    --------
    >>> from sh_opt.tpp import read_tpp, solve
    >>> res = solve(read_tpp("/work/shared/tpplib/EEuclideo.50.50.2.tpp"))  # doctest: +SKIP
    >>> res.objective, res.status.value  # doctest: +SKIP
    (1070.0, 'optimal')
    """
    from ._milp import solve_arrays

    if time_limit is not None and not time_limit > 0:
        raise ValueError(f"time_limit={time_limit!r} not understood; expected > 0 seconds")
    integral = _integral(tpp.dist, tpp.price)
    raw = solve_arrays(tpp.dist, tpp.depot, tpp.price, tpp.quantity, tpp.demand,
                       open_path=open_path, time_limit=time_limit, integral=integral,
                       connectivity=connectivity)
    if raw.status == "INFEASIBLE" or not raw.route:
        return TPPResult(tpp.name, (), math.nan, math.nan, raw.lower_bound,
                         SolveStatus.INFEASIBLE, raw.solve_time_s, open_path, {},
                         raw.iterations, raw.cuts)
    status = SolveStatus.OPTIMAL if raw.status == "OPTIMAL" else SolveStatus.TIME_LIMIT
    route = tuple(int(v) for v in raw.route)
    routing = tpp.tour_cost(route, closed=not open_path)
    purchase = tpp.purchase_cost(route)
    return TPPResult(tpp.name, route, routing, purchase, float(raw.lower_bound), status,
                     raw.solve_time_s, open_path, tpp.purchases(route), raw.iterations,
                     raw.cuts)

