"""The scavenger-hunt instance: a value, validated when built.

An :class:`Instance` holds named nodes, travel costs, a start node and objects. Each object has
an independent prior over *placements*; a placement is a set of nodes from which the object is
visible at once (usually one node). Costs come in one of three forms, kept so that a writer can
reproduce them:

``matrix``
    a complete ``n x n`` matrix of direct travel costs (it may violate the triangle inequality);
``euclidean``
    coordinates, costs are Euclidean distances;
``edges``
    the edges of an incomplete, undirected graph.

In every case :attr:`Instance.cost` is the metric closure (shortest-path costs) and
:meth:`Instance.route` expands a move into the node sequence of a shortest path on the map,
which is what a robot drives and what the ``walk`` movement model observes.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np
from scipy.sparse.csgraph import shortest_path

from .errors import InstanceError

__all__ = ["Instance", "HuntObject", "Placement", "Arrangement", "PROB_TOL", "COST_KINDS"]

PROB_TOL = 1e-9
"""Tolerance on the sum of an object's probabilities."""

COST_KINDS = ("matrix", "euclidean", "edges")

#: A shortest path through other nodes replaces the direct edge only if it is shorter by more
#: than this relative amount; otherwise floating-point noise (collinear points) would make the
#: ``walk`` model pass through nodes it should not.
_PATH_RTOL = 1e-9


@dataclass(frozen=True)
class Placement:
    """One possible placement of an object: the nodes it is visible from, and its probability."""

    nodes: tuple[int, ...]
    prob: float


@dataclass(frozen=True)
class HuntObject:
    """An object of the hunt with its prior over placements."""

    name: str
    placements: tuple[Placement, ...]

    @property
    def support(self) -> frozenset[int]:
        """Nodes where the object may be seen."""
        return frozenset(n for p in self.placements for n in p.nodes)


@dataclass(frozen=True)
class Arrangement:
    """A fixed arrangement: the index of each object's true placement."""

    name: str
    placement: tuple[int, ...]


def _as_prob(value: Any, where: str) -> float:
    """Convert a number or an ``"a/b"`` fraction into a probability in (0, 1]."""
    if isinstance(value, str):
        text = value.strip()
        try:
            if "/" in text:
                num, den = text.split("/")
                p = float(num) / float(den)
            else:
                p = float(text)
        except (ValueError, ZeroDivisionError):
            raise InstanceError(f"probability {value!r} is not a number", field=where) from None
    elif isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InstanceError(f"probability {value!r} is not a number", field=where)
    else:
        p = float(value)
    if not (0.0 < p <= 1.0):  # also rejects NaN
        raise InstanceError(f"probability {value!r} is outside (0, 1]", field=where)
    return p


def _check_cost(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InstanceError(f"cost {value!r} is not a number", field=where)
    c = float(value)
    if math.isnan(c) or math.isinf(c):
        raise InstanceError(f"cost {value!r} is not finite", field=where)
    if c < 0:
        raise InstanceError(f"cost {value!r} is negative", field=where)
    return c


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Instance:
    """An immutable, validated scavenger-hunt instance.

    Build one with :meth:`from_dict` (the plain structure of our JSON format, which every reader
    produces) or with :meth:`from_matrix`, :meth:`from_coords`, :meth:`from_edges`.

    Attributes
    ----------
    name
        Instance name.
    nodes
        Node names; nodes are referred to by their index in this tuple.
    start
        Index of the start node.
    objects
        The objects, each with its placements (node indices and probabilities).
    cost_kind
        ``"matrix"``, ``"euclidean"`` or ``"edges"``: how costs were given.
    direct
        Direct edge costs as given (``inf`` where there is no edge; zero diagonal).
    coords
        ``(n, 2)`` coordinates for ``euclidean`` instances, else ``None``.
    arrangements
        Fixed arrangements stored with the instance (e.g. the robot runs), possibly empty.
    metadata
        Free-form provenance (source file, generator seed, conversion rule ...).
    """

    name: str
    nodes: tuple[str, ...]
    start: int
    objects: tuple[HuntObject, ...]
    cost_kind: str
    direct: np.ndarray
    coords: np.ndarray | None = None
    arrangements: tuple[Arrangement, ...] = ()
    metadata: Mapping[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Instance:
        """Build an instance from the plain structure of the JSON format (see the schema).

        Raises
        ------
        InstanceError
            With the field at fault and the offending value.
        """
        if not isinstance(data, Mapping):
            raise InstanceError(f"expected an object at the top level, got {type(data).__name__}")
        raw_nodes = data.get("nodes")
        if not raw_nodes:
            raise InstanceError("the instance has no nodes", field="nodes")
        names: list[str] = []
        coords: list[tuple[float, float]] = []
        for i, node in enumerate(raw_nodes):
            if isinstance(node, Mapping):
                nm = node.get("name")
                if "x" in node or "y" in node:
                    coords.append(
                        (
                            _coord(node.get("x"), f"nodes[{i}].x"),
                            _coord(node.get("y"), f"nodes[{i}].y"),
                        )
                    )
            else:
                nm = node
            if not isinstance(nm, str) or not nm:
                raise InstanceError(
                    f"node name {nm!r} is not a non-empty string", field=f"nodes[{i}]"
                )
            names.append(nm)
        index = _index_names(names)
        costs = data.get("costs")
        if not isinstance(costs, Mapping):
            raise InstanceError("missing or invalid 'costs' object", field="costs")
        kind = costs.get("type")
        if kind == "matrix":
            direct = _matrix(costs.get("matrix"), len(names))
            xy = None
        elif kind == "euclidean":
            if len(coords) != len(names):
                raise InstanceError(
                    "euclidean costs need 'x' and 'y' on every node", field="nodes"
                )
            xy = np.array(coords, dtype=float)
            direct = _euclidean(xy)
        elif kind == "edges":
            direct = _edges(costs.get("edges"), index)
            xy = None
        else:
            raise InstanceError(
                f"unknown cost type {kind!r}; expected one of {', '.join(COST_KINDS)}",
                field="costs.type",
            )
        if xy is None and coords and len(coords) == len(names):
            xy = np.array(coords, dtype=float)  # display coordinates only
        start = data.get("start")
        if start is None:
            raise InstanceError("no start node given", field="start")
        if start not in index:
            raise InstanceError(f"start node {start!r} is not a node", field="start")
        objects = _objects(data.get("objects"), index)
        arrangements = _arrangements(data.get("arrangements", ()), objects, index)
        return cls(
            name=str(data.get("name", "")),
            nodes=tuple(names),
            start=index[start],
            objects=objects,
            cost_kind=kind,
            direct=direct,
            coords=xy,
            arrangements=arrangements,
            metadata=dict(data.get("metadata", {}) or {}),
        )

    @classmethod
    def from_matrix(
        cls,
        matrix: Sequence[Sequence[float]] | np.ndarray,
        objects: Mapping[str, Mapping[str | tuple[str, ...], float]],
        *,
        nodes: Sequence[str] | None = None,
        start: str | None = None,
        name: str = "",
    ) -> Instance:
        """Build from a complete cost matrix.

        ``objects`` maps an object name to ``{node or tuple of nodes: probability}``.
        ``nodes`` default to ``"0", "1", ...`` and ``start`` to the first node.

        Examples
        --------
        >>> inst = Instance.from_matrix([[0, 1], [1, 0]], {"mug": {"1": 1.0}})
        >>> inst.cost[inst.start, 1]
        1.0
        """
        m = np.asarray(matrix, dtype=float)
        names = list(nodes) if nodes is not None else [str(i) for i in range(len(m))]
        return cls.from_dict(
            {
                "name": name,
                "nodes": names,
                "start": start if start is not None else names[0],
                "costs": {"type": "matrix", "matrix": m.tolist()},
                "objects": _objects_dict(objects),
            }
        )

    @classmethod
    def from_coords(
        cls,
        coords: Mapping[str, tuple[float, float]],
        objects: Mapping[str, Mapping[str | tuple[str, ...], float]],
        *,
        start: str | None = None,
        name: str = "",
    ) -> Instance:
        """Build a complete Euclidean instance from ``{node: (x, y)}``."""
        names = list(coords)
        return cls.from_dict(
            {
                "name": name,
                "nodes": [{"name": n, "x": coords[n][0], "y": coords[n][1]} for n in names],
                "start": start if start is not None else names[0],
                "costs": {"type": "euclidean"},
                "objects": _objects_dict(objects),
            }
        )

    @classmethod
    def from_edges(
        cls,
        edges: Iterable[tuple[str, str, float]],
        objects: Mapping[str, Mapping[str | tuple[str, ...], float]],
        *,
        start: str,
        nodes: Sequence[str] | None = None,
        name: str = "",
    ) -> Instance:
        """Build from the undirected edges ``(a, b, cost)`` of an incomplete graph."""
        edges = [tuple(e) for e in edges]
        names = list(nodes) if nodes is not None else list(dict.fromkeys(
            n for a, b, _ in edges for n in (a, b)
        ))
        return cls.from_dict(
            {
                "name": name,
                "nodes": names,
                "start": start,
                "costs": {"type": "edges", "edges": [list(e) for e in edges]},
                "objects": _objects_dict(objects),
            }
        )

    def __post_init__(self) -> None:
        n = len(self.nodes)
        if n == 0:
            raise InstanceError("the instance has no nodes", field="nodes")
        if not self.objects:
            raise InstanceError("the instance has no objects", field="objects")
        _index_names(self.nodes)
        seen: set[str] = set()
        for k, obj in enumerate(self.objects):
            if obj.name in seen:
                raise InstanceError(f"duplicate object name {obj.name!r}", field=f"objects[{k}]")
            seen.add(obj.name)
        if self.direct.shape != (n, n):
            raise InstanceError(f"cost matrix has shape {self.direct.shape}, expected ({n}, {n})")
        if not 0 <= self.start < n:
            raise InstanceError(f"start index {self.start} is not a node", field="start")
        _readonly(self.direct)
        if self.coords is not None:
            _readonly(self.coords)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))
        # reachability of every node with positive probability
        reach = np.isfinite(self.cost[self.start])
        for k, obj in enumerate(self.objects):
            for node in sorted(obj.support):
                if not reach[node]:
                    raise InstanceError(
                        f"node {self.nodes[node]!r} has positive probability but cannot be "
                        f"reached from the start {self.nodes[self.start]!r}",
                        field=f"objects[{k}] {obj.name!r}",
                    )

    # ------------------------------------------------------------------ derived data
    @cached_property
    def _closure(self) -> tuple[np.ndarray, np.ndarray]:
        direct = self.direct
        n = len(self.nodes)
        if self.cost_kind == "euclidean":
            pred = np.tile(np.arange(n), (n, 1)).T.copy()
            return _readonly(direct.copy()), _readonly(pred)
        graph = np.where(np.isfinite(direct), direct, 0.0)
        # zero-cost edges must survive as edges: csgraph treats 0 as "no edge" in dense input
        zero_edge = np.isfinite(direct) & (direct == 0)
        np.fill_diagonal(zero_edge, False)
        graph[zero_edge] = np.finfo(float).tiny
        # Floyd-Warshall is ~2.5x faster than Dijkstra on dense graphs (1.0 s vs 2.7 s at n=1000)
        dense = np.isfinite(direct).sum() > n * n / 4
        dist, pred = shortest_path(
            graph, method="FW" if dense else "D", directed=True, return_predecessors=True
        )
        dist[zero_edge] = 0.0
        keep = np.isfinite(direct) & (direct <= dist * (1 + _PATH_RTOL) + 1e-300)
        dist = np.where(keep, direct, dist)
        rows = np.broadcast_to(np.arange(n)[:, None], (n, n))
        pred = np.where(keep, rows, pred)
        np.fill_diagonal(dist, 0.0)
        np.fill_diagonal(pred, -9999)
        return _readonly(dist), _readonly(pred)

    @property
    def cost(self) -> np.ndarray:
        """Shortest-path travel costs between all nodes (``inf`` if unreachable)."""
        return self._closure[0]

    @cached_property
    def is_metric_map(self) -> bool:
        """Whether every shortest path is a direct edge (then ``walk`` equals ``direct``)."""
        n = len(self.nodes)
        pred = self._closure[1]
        rows = np.broadcast_to(np.arange(n)[:, None], (n, n))
        off = ~np.eye(n, dtype=bool) & np.isfinite(self.cost)
        return bool(np.all(pred[off] == rows[off]))

    def route(self, a: int, b: int) -> list[int]:
        """Node sequence of a shortest path from ``a`` to ``b`` on the map, both included."""
        if a == b:
            return [a]
        pred = self._closure[1]
        if not np.isfinite(self.cost[a, b]):
            raise InstanceError(
                f"node {self.nodes[b]!r} cannot be reached from {self.nodes[a]!r}"
            )
        path = [b]
        while path[-1] != a:
            path.append(int(pred[a, path[-1]]))
        return path[::-1]

    @cached_property
    def next_hop(self) -> np.ndarray:
        """``next_hop[a, b]``: the first node after ``a`` on the shortest path to ``b``."""
        n = len(self.nodes)
        hop = np.full((n, n), -1, dtype=np.int64)
        for a in range(n):
            for b in range(n):
                if a != b and np.isfinite(self.cost[a, b]):
                    r = self.route(a, b)
                    hop[a, b] = r[1]
            hop[a, a] = a
        return _readonly(hop)

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return len(self.nodes)

    @property
    def n_objects(self) -> int:
        """Number of objects."""
        return len(self.objects)

    @cached_property
    def node_index(self) -> Mapping[str, int]:
        """Map node name -> index."""
        return MappingProxyType({n: i for i, n in enumerate(self.nodes)})

    @cached_property
    def object_index(self) -> Mapping[str, int]:
        """Map object name -> index."""
        return MappingProxyType({o.name: i for i, o in enumerate(self.objects)})

    @cached_property
    def support(self) -> frozenset[int]:
        """Nodes with positive prior probability for at least one object."""
        return frozenset().union(*(o.support for o in self.objects))

    @cached_property
    def tables(self) -> PlacementTables:
        """Flat numpy tables of all placements, used by the belief state."""
        return PlacementTables.build(self)

    @cached_property
    def n_arrangements(self) -> int:
        """Number of distinct arrangements (product of placement counts)."""
        return math.prod(len(o.placements) for o in self.objects)

    # ------------------------------------------------------------------ conversion
    def to_dict(self) -> dict[str, Any]:
        """The plain structure of the JSON format (inverse of :meth:`from_dict`)."""
        if self.coords is not None:
            nodes: list[Any] = [
                {"name": n, "x": float(x), "y": float(y)}
                for n, (x, y) in zip(self.nodes, self.coords, strict=True)
            ]
        else:
            nodes = list(self.nodes)
        if self.cost_kind == "matrix":
            costs: dict[str, Any] = {"type": "matrix", "matrix": self.direct.tolist()}
        elif self.cost_kind == "euclidean":
            costs = {"type": "euclidean"}
        else:
            costs = {"type": "edges", "edges": self.edge_list()}
        out: dict[str, Any] = {
            "format": "sh_opt-instance/1",
            "name": self.name,
            "nodes": nodes,
            "start": self.nodes[self.start],
            "costs": costs,
            "objects": [
                {
                    "name": o.name,
                    "placements": [
                        {"nodes": [self.nodes[i] for i in p.nodes], "p": p.prob}
                        for p in o.placements
                    ],
                }
                for o in self.objects
            ],
        }
        if self.arrangements:
            out["arrangements"] = [
                {
                    "name": a.name,
                    "placement": {
                        o.name: [self.nodes[i] for i in o.placements[j].nodes]
                        for o, j in zip(self.objects, a.placement, strict=True)
                    },
                }
                for a in self.arrangements
            ]
        if self.metadata:
            out["metadata"] = dict(self.metadata)
        return out

    def edge_list(self) -> list[list[Any]]:
        """Undirected edges ``[a, b, cost]`` (``a`` before ``b`` in node order)."""
        n = self.n_nodes
        return [
            [self.nodes[i], self.nodes[j], float(self.direct[i, j])]
            for i in range(n)
            for j in range(i + 1, n)
            if np.isfinite(self.direct[i, j])
        ]

    def replace(self, **changes: Any) -> Instance:
        """A validated copy with some fields changed (the plain-dict fields of :meth:`to_dict`)."""
        data = self.to_dict()
        data.update(changes)
        return Instance.from_dict(data)

    # ------------------------------------------------------------------ value semantics
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Instance):
            return NotImplemented
        return (
            self.name == other.name
            and self.nodes == other.nodes
            and self.start == other.start
            and self.objects == other.objects
            and self.cost_kind == other.cost_kind
            and np.array_equal(self.direct, other.direct)
            and (
                (self.coords is None and other.coords is None)
                or (
                    self.coords is not None
                    and other.coords is not None
                    and np.array_equal(self.coords, other.coords)
                )
            )
            and self.arrangements == other.arrangements
            and dict(self.metadata) == dict(other.metadata)
        )

    __hash__ = None  # type: ignore[assignment]

    def __getstate__(self) -> dict[str, Any]:
        # only the defining fields: derived caches are rebuilt on demand, and pickles stay small
        state = {f: getattr(self, f) for f in self.__dataclass_fields__}
        state["metadata"] = dict(self.metadata)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        for k, v in state.items():
            object.__setattr__(self, k, v)
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __repr__(self) -> str:
        return (
            f"Instance(name={self.name!r}, nodes={self.n_nodes}, objects={self.n_objects}, "
            f"start={self.nodes[self.start]!r}, costs={self.cost_kind!r}, "
            f"support={len(self.support)})"
        )


@dataclass(frozen=True, eq=False)
class PlacementTables:
    """All placements of an instance as flat arrays (one row per placement).

    Attributes
    ----------
    obj
        Object index of each placement.
    prob
        Prior probability of each placement.
    mask
        Python-int bitmask of the placement's nodes.
    inc_pl, inc_node
        The incidence entries (placement, node), one per node of each placement.
    pair_obj, pair_node, entry_pair
        Distinct (object, node) pairs and, for each incidence entry, its pair.
    node_placements
        For each node, the array of placements that contain it.
    first
        Index of each object's first placement (placements of an object are contiguous).
    """

    obj: np.ndarray
    prob: np.ndarray
    mask: tuple[int, ...]
    inc_pl: np.ndarray
    inc_node: np.ndarray
    pair_obj: np.ndarray
    pair_node: np.ndarray
    entry_pair: np.ndarray
    node_placements: tuple[np.ndarray, ...]
    first: np.ndarray

    @classmethod
    def build(cls, inst: Instance) -> PlacementTables:
        obj, prob, mask, inc_pl, inc_node, first = [], [], [], [], [], []
        for k, o in enumerate(inst.objects):
            first.append(len(obj))
            for p in o.placements:
                j = len(obj)
                obj.append(k)
                prob.append(p.prob)
                mask.append(sum(1 << n for n in p.nodes))
                for n in p.nodes:
                    inc_pl.append(j)
                    inc_node.append(n)
        inc_pl_a = np.array(inc_pl, dtype=np.int64)
        inc_node_a = np.array(inc_node, dtype=np.int64)
        obj_a = np.array(obj, dtype=np.int64)
        key = obj_a[inc_pl_a] * inst.n_nodes + inc_node_a
        uniq, entry_pair = np.unique(key, return_inverse=True)
        node_pl: list[list[int]] = [[] for _ in range(inst.n_nodes)]
        for j, n in zip(inc_pl, inc_node, strict=True):
            node_pl[n].append(j)
        return cls(
            obj=_readonly(obj_a),
            prob=_readonly(np.array(prob, dtype=float)),
            mask=tuple(mask),
            inc_pl=_readonly(inc_pl_a),
            inc_node=_readonly(inc_node_a),
            pair_obj=_readonly(uniq // inst.n_nodes),
            pair_node=_readonly(uniq % inst.n_nodes),
            entry_pair=_readonly(entry_pair.astype(np.int64)),
            node_placements=tuple(_readonly(np.array(x, dtype=np.int64)) for x in node_pl),
            first=_readonly(np.array(first, dtype=np.int64)),
        )


# ---------------------------------------------------------------------- builders (private)
def _coord(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InstanceError(f"coordinate {value!r} is not a number", field=where)
    if not math.isfinite(value):
        raise InstanceError(f"coordinate {value!r} is not finite", field=where)
    return float(value)


def _index_names(names: Sequence[str]) -> dict[str, int]:
    index: dict[str, int] = {}
    for i, nm in enumerate(names):
        if nm in index:
            raise InstanceError(f"duplicate node name {nm!r}", field=f"nodes[{i}]")
        index[nm] = i
    return index


def _matrix(raw: Any, n: int) -> np.ndarray:
    if not isinstance(raw, Sequence) or len(raw) != n:
        got = len(raw) if isinstance(raw, Sequence) else type(raw).__name__
        raise InstanceError(f"expected {n} rows, got {got}", field="costs.matrix")
    for i, row in enumerate(raw):
        if not isinstance(row, Sequence) or isinstance(row, str) or len(row) != n:
            got = len(row) if isinstance(row, Sequence) else type(row).__name__
            raise InstanceError(f"expected {n} entries, got {got}", field=f"costs.matrix[{i}]")
    try:  # fast path: a numeric array with valid entries; the loop below only names the culprit
        m = np.array(raw, dtype=float)
        ok = (
            m.shape == (n, n)
            and all(not isinstance(v, bool) for row in raw for v in row[:1])
            and bool(np.all(np.isfinite(m)))
            and bool(np.all(m >= 0))
            and not np.any(np.diagonal(m))
            and _numeric_rows(raw)
        )
    except (TypeError, ValueError):
        ok = False
    if ok:
        return m
    m = np.empty((n, n))
    for i, row in enumerate(raw):
        for j, v in enumerate(row):
            m[i, j] = _check_cost(v, f"costs.matrix[{i}][{j}]")
        if m[i, i] != 0:
            raise InstanceError(
                f"cost from a node to itself must be 0, got {row[i]!r}",
                field=f"costs.matrix[{i}][{i}]",
            )
    return m


def _numeric_rows(raw: Sequence[Sequence[Any]]) -> bool:
    """Whether every entry is an int or float (not a bool or a numeric string)."""
    if isinstance(raw, np.ndarray):
        return raw.dtype.kind in "iuf"
    numeric = (int, float, np.integer, np.floating)
    for row in raw:
        if isinstance(row, np.ndarray):
            if row.dtype.kind not in "iuf":
                return False
        elif not all(type(v) is not bool and isinstance(v, numeric) for v in row):
            return False
    return True


def _euclidean(xy: np.ndarray) -> np.ndarray:
    diff = xy[:, None, :] - xy[None, :, :]
    return np.sqrt((diff**2).sum(-1))


def _edges(raw: Any, index: Mapping[str, int]) -> np.ndarray:
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise InstanceError("expected a list of [a, b, cost] edges", field="costs.edges")
    n = len(index)
    m = np.full((n, n), np.inf)
    np.fill_diagonal(m, 0.0)
    for e, edge in enumerate(raw):
        where = f"costs.edges[{e}]"
        if not isinstance(edge, Sequence) or isinstance(edge, str) or len(edge) != 3:
            raise InstanceError(f"expected [a, b, cost], got {edge!r}", field=where)
        a, b, c = edge
        for end in (a, b):
            if end not in index:
                raise InstanceError(f"unknown node {end!r}", field=where)
        if a == b:
            raise InstanceError(f"edge from node {a!r} to itself", field=where)
        c = _check_cost(c, where)
        i, j = index[a], index[b]
        if np.isfinite(m[i, j]):
            raise InstanceError(f"repeated edge {a!r} - {b!r}", field=where)
        m[i, j] = m[j, i] = c
    return m


def _objects(raw: Any, index: Mapping[str, int]) -> tuple[HuntObject, ...]:
    if not raw:
        raise InstanceError("the instance has no objects", field="objects")
    out: list[HuntObject] = []
    seen: set[str] = set()
    for k, o in enumerate(raw):
        where = f"objects[{k}]"
        if not isinstance(o, Mapping):
            raise InstanceError(f"expected an object, got {o!r}", field=where)
        name = o.get("name")
        if not isinstance(name, str) or not name:
            raise InstanceError(f"object name {name!r} is not a non-empty string", field=where)
        where = f"object {name!r}"
        if name in seen:
            raise InstanceError(f"duplicate object name {name!r}", field=f"objects[{k}]")
        seen.add(name)
        pls = o.get("placements")
        if not pls:
            raise InstanceError("has no placement", field=where)
        placements: list[Placement] = []
        seen_sets: set[tuple[int, ...]] = set()
        for j, pl in enumerate(pls):
            pw = f"{where} placement {j}"
            if not isinstance(pl, Mapping):
                raise InstanceError(f"expected {{'nodes': [...], 'p': ...}}, got {pl!r}", field=pw)
            nodes = pl.get("nodes")
            if isinstance(nodes, str):
                nodes = [nodes]
            if not nodes:
                raise InstanceError("placement has no node", field=pw)
            idx = []
            for nm in nodes:
                if nm not in index:
                    raise InstanceError(f"unknown node {nm!r}", field=pw)
                idx.append(index[nm])
            key = tuple(sorted(set(idx)))
            if len(key) != len(idx):
                raise InstanceError(f"node listed twice in {list(nodes)!r}", field=pw)
            if key in seen_sets:
                names = [n for n in nodes]
                raise InstanceError(f"repeated placement {names!r}", field=pw)
            seen_sets.add(key)
            placements.append(Placement(nodes=key, prob=_as_prob(pl.get("p"), pw)))
        total = math.fsum(p.prob for p in placements)
        if abs(total - 1.0) > PROB_TOL:
            raise InstanceError(f"probabilities sum to {total!r}, expected 1", field=where)
        out.append(HuntObject(name=name, placements=tuple(placements)))
    return tuple(out)


def _arrangements(
    raw: Any, objects: Sequence[HuntObject], index: Mapping[str, int]
) -> tuple[Arrangement, ...]:
    out: list[Arrangement] = []
    names = {o.name: k for k, o in enumerate(objects)}
    for a, arr in enumerate(raw or ()):
        where = f"arrangements[{a}]"
        if not isinstance(arr, Mapping) or not isinstance(arr.get("placement"), Mapping):
            raise InstanceError("expected {'name': ..., 'placement': {object: node}}", field=where)
        name = str(arr.get("name", a))
        chosen = [-1] * len(objects)
        for obj_name, nodes in arr["placement"].items():
            if obj_name not in names:
                raise InstanceError(f"unknown object {obj_name!r}", field=f"{where} {name!r}")
            k = names[obj_name]
            nodes = [nodes] if isinstance(nodes, str) else list(nodes)
            for nm in nodes:
                if nm not in index:
                    raise InstanceError(f"unknown node {nm!r}", field=f"{where} {name!r}")
            want = {index[nm] for nm in nodes}
            match = [
                j for j, p in enumerate(objects[k].placements)
                if set(p.nodes) == want
                or (len(want) == 1 and want <= set(p.nodes))
            ]
            if len(match) != 1:
                why = "no" if not match else "more than one"
                raise InstanceError(
                    f"{why} placement of object {obj_name!r} matches {nodes!r}",
                    field=f"{where} {name!r}",
                )
            chosen[k] = match[0]
        missing = [objects[k].name for k, c in enumerate(chosen) if c < 0]
        if missing:
            raise InstanceError(f"no placement given for {missing!r}", field=f"{where} {name!r}")
        out.append(Arrangement(name=name, placement=tuple(chosen)))
    return tuple(out)


def _objects_dict(objects: Mapping[str, Mapping[Any, float]]) -> list[dict[str, Any]]:
    return [
        {
            "name": name,
            "placements": [
                {"nodes": [loc] if isinstance(loc, str) else list(loc), "p": p}
                for loc, p in dist.items()
            ],
        }
        for name, dist in objects.items()
    ]
