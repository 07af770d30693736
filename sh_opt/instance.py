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

import copy
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType
from typing import Any

import numpy as np

from ._build import (
    COST_KINDS,
    MAX_NODES,
    PROB_TOL,
    check_node_count,
    cost_bound,
    fields_from_dict,
    index_names,
    metric_closure,
    objects_dict,
    too_costly,
)
from .errors import InstanceError
from .placements import Arrangement, HuntObject, Placement, PlacementTables, frozen

__all__ = [
    "Instance", "HuntObject", "Placement", "Arrangement", "PlacementTables", "PROB_TOL",
    "COST_KINDS", "MAX_NODES",
]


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
        return cls(**fields_from_dict(data))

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
        >>> float(inst.cost[inst.start, 1])
        1.0
        """
        m = np.asarray(matrix, dtype=float)
        names = list(nodes) if nodes is not None else [str(i) for i in range(len(m))]
        return cls.from_dict(
            {
                "name": name,
                "nodes": names,
                "start": start if start is not None else next(iter(names), None),
                "costs": {"type": "matrix", "matrix": m.tolist()},
                "objects": objects_dict(objects),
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
                "start": start if start is not None else next(iter(names), None),
                "costs": {"type": "euclidean"},
                "objects": objects_dict(objects),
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
                "objects": objects_dict(objects),
            }
        )

    @classmethod
    def from_networkx(
        cls,
        graph: Any,
        start: Any = None,
        objects: Mapping[str, Mapping[Any, float]] | None = None,
        *,
        weight: str | None = "weight",
        name: str | None = None,
    ) -> Instance:
        """Build from a networkx graph: a robot's topological map in one line.

        ``objects`` maps an object name to ``{node: probability}``; edge costs come from the
        ``weight`` attribute (``None``: unit costs) and travel costs are their metric
        closure; a ``DiGraph`` gives one-way edges; node names are ``str(node)``. Without
        ``start`` / ``objects`` they are read from the graph's attributes (as
        :meth:`to_networkx` writes them). The rules: :mod:`sh_opt.formats.graphml_format`.

        Examples
        --------
        >>> import networkx as nx
        >>> g = nx.path_graph(3)
        >>> nx.set_edge_attributes(g, 2.0, "weight")
        >>> inst = Instance.from_networkx(g, start=0, objects={"mug": {2: 0.5, 1: 0.5}})
        >>> inst.nodes, float(inst.cost[0, 2])
        (('0', '1', '2'), 4.0)
        """
        from .formats.graphml_format import from_networkx

        return from_networkx(graph, start, objects, weight=weight, name=name)

    def to_networkx(self) -> Any:
        """The instance as a networkx ``Graph`` (``DiGraph`` for a directed map): edges with
        their ``weight``, node attributes ``x``/``y`` and ``p_<object>`` (the prior of each
        single-node placement), the graph attributes ``start``, ``name``, ``costs``,
        ``objects`` (the exact prior), ``metadata``; ``Instance.from_networkx`` of it gives
        an equal instance."""
        from .formats.graphml_format import to_networkx

        return to_networkx(self)

    def __post_init__(self) -> None:
        n = len(self.nodes)
        if n == 0:
            raise InstanceError("the instance has no nodes", field="nodes")
        check_node_count(n)
        # copies the instance owns, in immutable memory (see placements.frozen): the caller's
        # arrays stay theirs, and no one can make these writable again
        try:
            object.__setattr__(self, "direct", frozen(self.direct, float))
            if self.coords is not None:
                object.__setattr__(self, "coords", frozen(self.coords, float))
        except (TypeError, ValueError) as exc:
            raise InstanceError(f"costs or coordinates are not numeric arrays: {exc}") from None
        if not self.objects:
            raise InstanceError("the instance has no objects", field="objects")
        index_names(self.nodes)
        seen: set[str] = set()
        for k, obj in enumerate(self.objects):
            if obj.name in seen:
                raise InstanceError(f"duplicate object name {obj.name!r}", field=f"objects[{k}]")
            seen.add(obj.name)
        if self.direct.shape != (n, n):
            raise InstanceError(f"cost matrix has shape {self.direct.shape}, expected ({n}, {n})")
        if not 0 <= self.start < n:
            raise InstanceError(f"start index {self.start} is not a node", field="start")
        if self.coords is not None and self.coords.shape != (n, 2):
            raise InstanceError(f"coordinates have shape {self.coords.shape}, expected ({n}, 2)",
                                field="nodes")
        finite = np.isfinite(self.direct)
        if np.any(np.isnan(self.direct)) or np.any(self.direct[finite] < 0):
            i, j = map(int, np.argwhere(np.isnan(self.direct) | (self.direct < 0))[0])
            raise InstanceError(f"cost {float(self.direct[i, j])!r} from {self.nodes[i]!r} to "
                                f"{self.nodes[j]!r} is negative or not a number", field="direct")
        if finite.any() and self.direct[finite].max() > cost_bound(n):
            i, j = map(int, np.argwhere(finite & (self.direct > cost_bound(n)))[0])
            raise InstanceError(f"from {self.nodes[i]!r} to {self.nodes[j]!r}: "
                                f"{too_costly(float(self.direct[i, j]), n)}", field="direct")
        # a deep copy: nothing the caller keeps aliases the instance's metadata
        object.__setattr__(self, "metadata", MappingProxyType(copy.deepcopy(dict(self.metadata))))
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
        return metric_closure(self.direct, self.cost_kind)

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
        pred = self._closure[1]
        src, dst = np.nonzero(np.isfinite(self.cost) & ~np.eye(n, dtype=bool))
        # walk every path back from its end, as route() does, all paths at once
        cur = dst.copy()
        todo = np.arange(len(src))
        for _ in range(n):
            if not len(todo):
                break
            back = pred[src[todo], cur[todo]]
            more = back != src[todo]
            cur[todo[more]] = back[more]
            todo = todo[more]
        hop = np.full((n, n), -1, dtype=np.int64)
        hop[src, dst] = cur
        np.fill_diagonal(hop, np.arange(n))
        return frozen(hop)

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

    def all_arrangements(self) -> list[tuple[tuple[int, ...], float]]:
        """Every arrangement (placement index per object) with its prior probability.

        Objects are independent, so the probability is the product of the placements'.
        There are :attr:`n_arrangements` of them: check that number before calling.
        """
        return [
            (arr, math.prod(o.placements[j].prob for o, j in zip(self.objects, arr, strict=True)))
            for arr in itertools.product(*(range(len(o.placements)) for o in self.objects))
        ]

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
        elif self.is_directed:
            costs = {"type": "edges", "directed": True, "edges": self.edge_list()}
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
            out["metadata"] = copy.deepcopy(dict(self.metadata))
        return out

    @cached_property
    def is_directed(self) -> bool:
        """Whether some direct cost differs from its way back (a one-way or asymmetric map)."""
        return not np.array_equal(self.direct, self.direct.T)

    def edge_list(self) -> list[list[Any]]:
        """The edges ``[a, b, cost]``: two-way edges once (``a`` before ``b`` in node order),
        or, on a directed map (:attr:`is_directed`), every one-way edge ``a -> b``."""
        n = self.n_nodes
        d = self.direct
        if self.is_directed:
            rows, cols = np.nonzero(np.isfinite(d) & ~np.eye(n, dtype=bool))
        else:
            rows, cols = np.nonzero(np.triu(np.isfinite(d), 1))
        return [[self.nodes[i], self.nodes[j], float(d[i, j])]
                for i, j in zip(rows.tolist(), cols.tolist(), strict=True)]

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
        # an unpickled array is a fresh, writable one: freeze it again
        object.__setattr__(self, "direct", frozen(self.direct, float))
        if self.coords is not None:
            object.__setattr__(self, "coords", frozen(self.coords, float))
        object.__setattr__(self, "metadata", MappingProxyType(dict(self.metadata)))

    def __repr__(self) -> str:
        return (
            f"Instance(name={self.name!r}, nodes={self.n_nodes}, objects={self.n_objects}, "
            f"start={self.nodes[self.start]!r}, costs={self.cost_kind!r}, "
            f"support={len(self.support)})"
        )


