"""The traveling purchaser problem (TPP) instance, as TPPLIB defines it.

A TPP instance has a depot and markets with planar coordinates, products with a demand, and
offers ``(price, quantity)`` of markets for products. A solution is a closed tour from the depot
(or, for the scavenger hunt, an open path from the start) through a set of markets that can
together supply every demand; its cost is the routing cost plus the purchase cost, where at
each visited market one buys ``min(offer, remaining demand)``, cheapest first.

This is not a hunt :class:`~sh_opt.Instance`: :func:`sh_opt.tpp.to_hunt` converts one.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from .._build import COST_LIMIT, check_node_count
from ..errors import InstanceError
from ..placements import frozen

__all__ = ["TPPInstance", "DISTANCE_RULES", "MAX_INT", "distance_matrix", "greedy_purchase"]

#: Largest quantity, demand or total supply of a product: 2^53, the largest integer a double
#: (as HiGHS, the solver, uses) represents exactly; larger ones are refused, never wrapped.
MAX_INT = 2**53
#: Distance rules: ``floor`` (TPPLIB's published optima), ``nint`` (TSPLIB EUC_2D), ``euclidean``.
DISTANCE_RULES = ("floor", "nint", "euclidean")


def distance_matrix(coords: np.ndarray, rule: str = "floor") -> np.ndarray:
    """Pairwise planar distances under a rounding rule.

    Parameters
    ----------
    coords : numpy.ndarray
        ``(n, 2)`` coordinates.
    rule : str
        ``"floor"`` = ``floor(sqrt(dx^2 + dy^2))`` (the rule behind TPPLIB's published optima;
        it breaks the triangle inequality by up to 1), ``"nint"`` = TSPLIB's ``EUC_2D``
        (``floor(d + 0.5)``), ``"euclidean"`` = the exact real distance.

    Returns
    -------
    numpy.ndarray
        Symmetric ``(n, n)`` float matrix with a zero diagonal.
    """
    if rule not in DISTANCE_RULES:
        raise InstanceError(
            f"unknown distance rule {rule!r}; expected one of {', '.join(DISTANCE_RULES)}",
            field="distance",
        )
    xy = np.asarray(coords, dtype=float)
    diff = xy[:, None, :] - xy[None, :, :]
    with np.errstate(over="ignore"):  # an overflow is inf, refused by TPPInstance
        d = np.sqrt((diff**2).sum(-1))
    if rule == "floor":
        d = np.floor(d)
    elif rule == "nint":
        d = np.floor(d + 0.5)
    return d


def greedy_purchase(
    price: np.ndarray, quantity: np.ndarray, demand: np.ndarray, visited: Iterable[int]
) -> tuple[dict[tuple[int, int], int], dict[int, int]]:
    """The cheapest purchase at the ``visited`` nodes, product by product (THE purchase rule).

    For each product with positive demand, buy ``min(offer, remaining demand)`` at the visited
    markets in increasing price order (ties: the lower node). For one product with bounded
    offers this greedy rule is optimal (a fractional knapsack with integer data).

    Parameters
    ----------
    price, quantity : numpy.ndarray
        ``(n, K)`` unit prices and integer quantities (0 = not offered).
    demand : numpy.ndarray
        ``(K,)`` integer demands.
    visited : iterable of int
        Node indices (repeats and non-markets are harmless).

    Returns
    -------
    plan : dict
        ``{(node, product): units}`` bought, in product order then cheapest first.
    unmet : dict
        ``{product: units}`` of demand the visited markets cannot supply (empty if feasible).
    """
    idx = np.array(sorted({int(v) for v in visited}), dtype=int)
    plan: dict[tuple[int, int], int] = {}
    unmet: dict[int, int] = {}
    for p in np.flatnonzero(np.asarray(demand) > 0):
        need = int(demand[p])
        for j in np.argsort(price[idx, p], kind="stable"):
            take = min(int(quantity[idx[j], p]), need)
            if take > 0:
                plan[(int(idx[j]), int(p))] = take
                need -= take
                if need == 0:
                    break
        if need > 0:
            unmet[int(p)] = need
    return plan, unmet


@dataclass(frozen=True, eq=False)
class TPPInstance:
    """An immutable, validated TPP instance.

    Attributes
    ----------
    name : str
        Instance name (the file stem when read from a file).
    coords : numpy.ndarray
        ``(n, 2)`` coordinates of the depot and the markets (node ``i`` = file node ``i + 1``).
    depot : int
        Index of the depot (0 in TPPLIB files).
    price : numpy.ndarray
        ``(n, K)`` unit price of product ``k`` at node ``i`` (``inf`` where not offered).
    quantity : numpy.ndarray
        ``(n, K)`` integer quantity offered (0 where not offered).
    demand : numpy.ndarray
        ``(K,)`` integer demand of every product.
    distance : str
        The distance rule, one of :data:`DISTANCE_RULES`.
    metadata : Mapping
        Provenance (source file and its SHA-256, header fields); read-only.

    The arrays are the instance's own copies in immutable memory: read-only, and numpy
    refuses to make them writable again.
    """

    name: str
    coords: np.ndarray
    depot: int
    price: np.ndarray
    quantity: np.ndarray
    demand: np.ndarray
    distance: str = "floor"
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # copies the instance owns, in immutable memory: the caller's arrays stay theirs and
        # no one can make these writable again (see sh_opt.placements.frozen)
        try:
            for name, dtype in (("coords", float), ("price", float), ("quantity", None),
                                ("demand", None)):
                object.__setattr__(self, name, frozen(getattr(self, name), dtype))
        except (TypeError, ValueError, OverflowError) as exc:
            raise InstanceError(f"coords, price, quantity and demand must be numeric arrays: "
                                f"{exc}") from None
        for name in ("quantity", "demand"):
            arr = getattr(self, name)
            if arr.dtype.kind not in "iu":
                raise InstanceError(f"{name} must be an integer array, got dtype {arr.dtype}",
                                    field=name)
            object.__setattr__(self, name, frozen(arr, np.int64))
        if self.price.ndim != 2:
            raise InstanceError(f"price has shape {self.price.shape}, expected (n, K)")
        n, k = self.price.shape
        check_node_count(n, "nodes (DIMENSION)", "coords")
        if self.coords.shape != (n, 2):
            raise InstanceError(f"coords have shape {self.coords.shape}, expected ({n}, 2)")
        if self.quantity.shape != (n, k) or self.demand.shape != (k,):
            raise InstanceError("price, quantity and demand shapes disagree")
        if not 0 <= self.depot < n:
            raise InstanceError(f"depot index {self.depot} is not a node", field="depot")
        if self.distance not in DISTANCE_RULES:
            distance_matrix(self.coords[:1], self.distance)  # raises the standard message
        if not np.all(np.isfinite(self.coords)):
            i = int(np.argwhere(~np.isfinite(self.coords))[0, 0])
            raise InstanceError(f"node {i + 1}: coordinates {self.coords[i].tolist()} are not "
                                "finite", field="coords")
        if not np.all(np.isfinite(self.dist)):
            a, b = (int(v) for v in np.argwhere(~np.isfinite(self.dist))[0])
            raise InstanceError(f"nodes {a + 1} and {b + 1}: their distance overflows (coordinates "
                                f"{self.coords[a].tolist()} and {self.coords[b].tolist()})",
                                field="coords")
        if np.any(self.quantity < 0):
            i, p = (int(v) for v in np.argwhere(self.quantity < 0)[0])
            raise InstanceError(f"node {i + 1}, product {p + 1}: quantity "
                                f"{int(self.quantity[i, p])} is negative", field="offers")
        offered = self.quantity > 0
        if not np.all(np.isfinite(self.price[offered])):
            i, p = (int(v) for v in np.argwhere(offered & ~np.isfinite(self.price))[0])
            raise InstanceError(f"node {i + 1}, product {p + 1}: the offered price "
                                f"{float(self.price[i, p])!r} is not finite", field="offers")
        if offered[self.depot].any():
            raise InstanceError("the depot must not offer products", field="offers")
        if np.any(self.demand < 0):
            raise InstanceError("negative demand", field="demand")
        for arr, what in ((self.quantity, "quantity"), (self.demand, "demand")):
            if arr.size and int(arr.max()) > MAX_INT:
                i = np.unravel_index(int(np.argmax(arr)), arr.shape)
                where = (f"node {i[0] + 1}, product {i[1] + 1}: " if arr.ndim == 2
                         else f"product {i[0] + 1}: ")
                raise InstanceError(f"{where}{what} {int(arr[i])} exceeds {MAX_INT} = 2^53, the "
                                    "largest integer the solver represents exactly",
                                    field="offers" if arr.ndim == 2 else "demand")
        # sums in floats first: int64 sums of k values up to 2^53 could wrap
        for p in np.flatnonzero(self.quantity.sum(axis=0, dtype=float) > MAX_INT):
            raise InstanceError(f"product {p + 1}: the total supply "
                                f"{sum(int(q) for q in self.quantity[:, p])} exceeds {MAX_INT} "
                                "= 2^53, the largest integer the solver represents exactly",
                                field="offers")
        for p in range(k):
            supply = int(self.quantity[:, p].sum())
            if supply < self.demand[p]:
                raise InstanceError(
                    f"product {p + 1}: demand {int(self.demand[p])} exceeds the total "
                    f"supply {supply}",
                    field="demand",
                )
        self._check_cost_range(offered)
        object.__setattr__(self, "metadata",
                           MappingProxyType(copy.deepcopy(dict(self.metadata))))

    def _check_cost_range(self, offered: np.ndarray) -> None:
        """Refuse prices whose sums could overflow: the most expensive purchase (every demand
        at its highest offered price) must stay below :data:`sh_opt._build.COST_LIMIT`."""
        # distances need no check of their own: one above 1e300 / n^2 would have a square
        # beyond the float range, and is refused above as an overflow
        if offered.any():
            top = np.where(offered, self.price, 0.0).max(axis=0)
            worst = math.fsum(float(t) * float(q) for t, q in zip(top, self.demand, strict=True))
            if not worst <= COST_LIMIT:
                p = int(np.argmax(top * self.demand.astype(float)))
                raise InstanceError(f"product {p + 1}: prices up to {float(top[p])!r} for a demand "
                                    f"of {int(self.demand[p])}: the largest purchase cost "
                                    f"{worst:.4g} exceeds {COST_LIMIT:g}, so sums of costs could "
                                    "overflow", field="offers")

    # ------------------------------------------------------------------ derived data
    @property
    def n_nodes(self) -> int:
        """Number of nodes, depot included (TPPLIB's ``DIMENSION``)."""
        return int(self.price.shape[0])

    @property
    def n_products(self) -> int:
        """Number of products ``K``."""
        return int(self.price.shape[1])

    @cached_property
    def dist(self) -> np.ndarray:
        """The raw distance matrix under :attr:`distance` (not a metric under ``floor``)."""
        return frozen(distance_matrix(self.coords, self.distance))

    @cached_property
    def capacitated(self) -> bool:
        """Whether some market cannot cover a product's whole demand alone (Class 4)."""
        offered = self.quantity > 0
        return bool(np.any(offered & (self.quantity < self.demand[None, :])))

    def markets_of(self, product: int) -> np.ndarray:
        """Indices of the nodes that offer ``product``."""
        return np.flatnonzero(self.quantity[:, product] > 0)

    def offers(self) -> list[tuple[int, int, float, int]]:
        """All offers as ``(node, product, price, quantity)``, sorted by node then product."""
        rows, cols = np.nonzero(self.quantity > 0)
        return [
            (int(i), int(p), float(self.price[i, p]), int(self.quantity[i, p]))
            for i, p in zip(rows, cols, strict=True)
        ]

    def purchases(self, visited: Iterable[int]) -> dict[tuple[int, int], int]:
        """The units bought at the ``visited`` nodes: ``{(node, product): units}``.

        Buys ``min(offer, remaining demand)`` at the cheapest visited markets first (ties: the
        lower node; the greedy rule is optimal for one product with bounded offers), see
        :func:`greedy_purchase`.

        Raises
        ------
        InstanceError
            If the visited markets cannot supply some demand.
        """
        plan, unmet = greedy_purchase(self.price, self.quantity, self.demand, visited)
        if unmet:
            p, need = next(iter(unmet.items()))
            raise InstanceError(
                f"product {p + 1}: the visited markets leave {need} of demand "
                f"{int(self.demand[p])} unbought",
                field="tour",
            )
        return plan

    def purchase_cost(self, visited: Iterable[int]) -> float:
        """Cheapest cost of buying every demand at the ``visited`` nodes (:meth:`purchases`).

        Raises
        ------
        InstanceError
            If the visited markets cannot supply some demand.
        """
        plan = self.purchases(visited)
        return float(sum(u * float(self.price[i, p]) for (i, p), u in plan.items()))

    def tour_cost(self, tour: list[int] | tuple[int, ...], *, closed: bool = True) -> float:
        """Routing cost of a node sequence under the raw distances :attr:`dist`."""
        if len(tour) < 2:
            return 0.0
        legs = list(zip(tour[:-1], tour[1:], strict=True))
        if closed:
            legs.append((tour[-1], tour[0]))
        return float(sum(self.dist[a, b] for a, b in legs))

    def with_distance(self, rule: str) -> TPPInstance:
        """The same instance under another distance rule."""
        return TPPInstance(
            self.name, self.coords.copy(), self.depot, self.price.copy(),
            self.quantity.copy(), self.demand.copy(), rule, dict(self.metadata),
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, TPPInstance):
            return NotImplemented
        return (
            self.name == other.name
            and self.depot == other.depot
            and self.distance == other.distance
            and np.array_equal(self.coords, other.coords)
            and np.array_equal(self.price, other.price)
            and np.array_equal(self.quantity, other.quantity)
            and np.array_equal(self.demand, other.demand)
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        kind = "capacitated" if self.capacitated else "uncapacitated"
        return (
            f"TPPInstance(name={self.name!r}, nodes={self.n_nodes}, "
            f"products={self.n_products}, {kind}, distance={self.distance!r})"
        )
