"""Building an instance from its plain structure: parsing, validation, metric closure.

Private to :mod:`sh_opt.instance`; every check names the field and the offending value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.sparse import csr_array
from scipy.sparse.csgraph import shortest_path

from .errors import InstanceError
from .placements import Arrangement, HuntObject, Placement, frozen

PROB_TOL = 1e-9
"""Tolerance on the sum of an object's probabilities."""

COST_KINDS = ("matrix", "euclidean", "edges")

#: Most nodes an instance may have. Its ``n x n`` float64 matrices (direct costs, closure,
#: predecessors, next hops) take ``8 n^2`` bytes each (200 MB at 5000 nodes) and the metric
#: closure is cubic; a larger request (``generate(10**9)``, a DIMENSION of 10^9) is refused
#: at once, before anything is allocated.
MAX_NODES = 5000

#: Every finite direct cost must satisfy ``cost * n_nodes**2 <= COST_LIMIT``: a shortest path
#: has fewer than ``n`` legs and a hunt visits fewer than ``n`` targets, so any hunt's travel
#: is at most ``COST_LIMIT``, and sums and means over up to 10^8 hunts stay finite (float64
#: overflows at 1.8e308). Costs beyond it are refused at build time, naming the entry.
COST_LIMIT = 1e300


def cost_bound(n: int) -> float:
    """The largest finite direct cost an ``n``-node instance accepts (see :data:`COST_LIMIT`)."""
    return COST_LIMIT / max(n, 1) ** 2


def too_costly(value: float, n: int) -> str:
    """The message for a cost above :func:`cost_bound`."""
    return (f"cost {value!r} is too large: with {n} nodes a cost must be at most "
            f"{cost_bound(n):.4g} (max cost x n_nodes^2 <= {COST_LIMIT:g}, so that no sum of "
            "travel costs can overflow)")


def check_node_count(n: int, what: str = "nodes", field: str | None = "nodes") -> None:
    """Refuse more than :data:`MAX_NODES` nodes (before anything of size ``n^2`` is made)."""
    if n > MAX_NODES:
        raise InstanceError(f"{n} {what} is more than the {MAX_NODES} an instance may have "
                            f"(its n x n cost matrices would take {8 * n * n / 1e9:.3g} GB "
                            "each)", field=field)

#: A shortest path through other nodes replaces the direct edge only if it is shorter by more
#: than this relative amount; otherwise floating-point noise (collinear points) would make the
#: ``walk`` model pass through nodes it should not.
PATH_RTOL = 1e-9


def fields_from_dict(data: Mapping[str, Any]) -> dict[str, Any]:
    """The validated fields of an :class:`~sh_opt.Instance` from the JSON structure."""
    if not isinstance(data, Mapping):
        raise InstanceError(f"expected an object at the top level, got {type(data).__name__}")
    raw_nodes = _list(data.get("nodes"), "nodes", "nodes")
    if not raw_nodes:
        raise InstanceError("the instance has no nodes", field="nodes")
    check_node_count(len(raw_nodes))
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
    index = index_names(names)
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
        direct = _euclidean(xy, names)
    elif kind == "edges":
        directed = costs.get("directed", False)
        if not isinstance(directed, bool):
            raise InstanceError(f"expected true or false, got {directed!r}",
                                field="costs.directed")
        direct = _edges(costs.get("edges"), index, directed)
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
    if not isinstance(start, str) or start not in index:
        raise InstanceError(f"start node {start!r} is not a node", field="start")
    objects = _objects(data.get("objects"), index)
    arrangements = _arrangements(data.get("arrangements", ()), objects, index)
    metadata = data.get("metadata") or {}
    if not isinstance(metadata, Mapping):
        raise InstanceError(f"expected an object, got {metadata!r}", field="metadata")
    return dict(
        name=str(data.get("name", "")),
        nodes=tuple(names),
        start=index[start],
        objects=objects,
        cost_kind=kind,
        direct=direct,
        coords=xy,
        arrangements=arrangements,
        metadata=dict(metadata),
    )


def metric_closure(direct: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Shortest-path costs and the predecessor matrix (``pred[a, b]``: node before ``b``)."""
    n = len(direct)
    if kind == "euclidean":
        pred = np.tile(np.arange(n), (n, 1)).T.copy()
        return frozen(direct), frozen(pred)
    graph = np.where(np.isfinite(direct), direct, 0.0)
    # zero-cost edges must survive as edges: csgraph treats 0 as "no edge" (and, in dense
    # input, anything within 1e-8 of 0, so the graph goes in as a sparse array)
    zero_edge = np.isfinite(direct) & (direct == 0)
    np.fill_diagonal(zero_edge, False)
    graph[zero_edge] = np.finfo(float).tiny
    # Floyd-Warshall is ~2.5x faster than Dijkstra on dense graphs (1.0 s vs 2.7 s at n=1000)
    dense = np.isfinite(direct).sum() > n * n / 4
    dist, pred = shortest_path(
        csr_array(graph), method="FW" if dense else "D", directed=True, return_predecessors=True
    )
    if zero_edge.any():  # a path of zero-cost edges costs 0, not a multiple of `tiny`
        zero_hops = shortest_path(zero_edge.astype(float), directed=True, unweighted=True)
        dist[np.isfinite(zero_hops)] = 0.0
    keep = np.isfinite(direct) & (direct <= dist * (1 + PATH_RTOL) + 1e-300)
    dist = np.where(keep, direct, dist)
    rows = np.broadcast_to(np.arange(n)[:, None], (n, n))
    pred = np.where(keep, rows, pred)
    np.fill_diagonal(dist, 0.0)
    np.fill_diagonal(pred, -9999)
    return frozen(dist), frozen(pred)


def _list(raw: Any, what: str, where: str) -> Sequence[Any]:
    """``raw`` if it is a list (or tuple), else an error naming ``what`` was expected."""
    if raw is None:
        return ()
    if isinstance(raw, str) or not isinstance(raw, Sequence):
        raise InstanceError(f"expected a list of {what}, got {raw!r}", field=where)
    return raw


def _node_names(raw: Any, index: Mapping[str, int], where: str) -> list[str]:
    """A node name or a list of them, each a known node."""
    names = [raw] if isinstance(raw, str) else list(_list(raw, "node names", where))
    for nm in names:
        if not isinstance(nm, str) or nm not in index:
            raise InstanceError(f"unknown node {nm!r}", field=where)
    return names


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
        raise InstanceError(f"probability {_shown(value)} is not a number", field=where)
    else:
        p = _float(value)
    if not (0.0 < p <= 1.0):  # also rejects NaN
        raise InstanceError(f"probability {value!r} is outside (0, 1]", field=where)
    return p


def _shown(value: Any) -> str:
    """``repr`` of a value for a message, a huge integer shortened to its magnitude."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10**30:
        return f"{'-' if value < 0 else ''}~10^{len(str(abs(value))) - 1}"
    return repr(value)


def _float(value: Any) -> float:
    """``float(value)``; an integer too large for a float is ``inf`` (then refused)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf if value > 0 else -math.inf


def _check_cost(value: Any, where: str, n: int) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise InstanceError(f"cost {_shown(value)} is not a number", field=where)
    c = _float(value)
    if math.isnan(c) or math.isinf(c):
        raise InstanceError(f"cost {_shown(value)} is not finite", field=where)
    if c < 0:
        raise InstanceError(f"cost {_shown(value)} is negative", field=where)
    if c > cost_bound(n):
        raise InstanceError(too_costly(c, n), field=where)
    return c


def _coord(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise InstanceError(f"coordinate {_shown(value)} is not a number", field=where)
    if not math.isfinite(_float(value)):
        raise InstanceError(f"coordinate {_shown(value)} is not finite", field=where)
    return float(value)


def index_names(names: Sequence[str]) -> dict[str, int]:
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
            and bool(np.all(np.isfinite(m)))
            and bool(np.all(m >= 0))
            and not np.any(np.diagonal(m))
            and _numeric_rows(raw)
        )
    except (TypeError, ValueError, OverflowError):
        ok = False
    if ok:
        if m.size and m.max() > cost_bound(n):
            i, j = map(int, np.argwhere(m > cost_bound(n))[0])
            raise InstanceError(too_costly(float(m[i, j]), n), field=f"costs.matrix[{i}][{j}]")
        return m
    m = np.empty((n, n))
    for i, row in enumerate(raw):
        for j, v in enumerate(row):
            m[i, j] = _check_cost(v, f"costs.matrix[{i}][{j}]", n)
        if m[i, i] != 0:
            raise InstanceError(
                f"cost from a node to itself must be 0, got {row[i]!r}",
                field=f"costs.matrix[{i}][{i}]",
            )
    return m


def _numeric_rows(raw: Sequence[Sequence[Any]]) -> bool:
    """Whether every entry is an int or float (not a bool or a numeric string)."""
    numeric = (int, float, np.integer, np.floating)
    return all(type(v) is not bool and isinstance(v, numeric) for row in raw for v in row)


def _euclidean(xy: np.ndarray, names: Sequence[str]) -> np.ndarray:
    with np.errstate(over="ignore", invalid="ignore"):
        diff = xy[:, None, :] - xy[None, :, :]
        d = np.sqrt((diff**2).sum(-1))
    if not np.all(np.isfinite(d)):
        i, j = map(int, np.argwhere(~np.isfinite(d))[0])
        raise InstanceError(
            f"the distance between nodes {names[i]!r} and {names[j]!r} overflows "
            f"(coordinates {tuple(xy[i].tolist())} and {tuple(xy[j].tolist())})",
            field="nodes",
        )
    # no cost_bound check needed: a distance beyond it (>= 4e292 for n <= MAX_NODES) would
    # have a square beyond the float range, refused just above as an overflow
    return d


def _edges(raw: Any, index: Mapping[str, int], directed: bool = False) -> np.ndarray:
    """Direct costs of an incomplete graph: ``[a, b, cost]`` edges, two-way unless
    ``directed`` (then each edge goes from ``a`` to ``b`` only)."""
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
            if not isinstance(end, str) or end not in index:
                raise InstanceError(f"unknown node {end!r}", field=where)
        if a == b:
            raise InstanceError(f"edge from node {a!r} to itself", field=where)
        c = _check_cost(c, f"{where} ({a!r} - {b!r})", n)
        i, j = index[a], index[b]
        if np.isfinite(m[i, j]):
            arrow = "->" if directed else "-"
            raise InstanceError(f"repeated edge {a!r} {arrow} {b!r}", field=where)
        m[i, j] = c
        if not directed:
            m[j, i] = c
    return m


def _objects(raw: Any, index: Mapping[str, int]) -> tuple[HuntObject, ...]:
    raw = _list(raw, "objects", "objects")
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
        pls = _list(o.get("placements"), "placements", where)
        if not pls:
            raise InstanceError("has no placement", field=where)
        placements: list[Placement] = []
        seen_sets: set[tuple[int, ...]] = set()
        for j, pl in enumerate(pls):
            pw = f"{where} placement {j}"
            if not isinstance(pl, Mapping):
                raise InstanceError(f"expected {{'nodes': [...], 'p': ...}}, got {pl!r}", field=pw)
            nodes = _node_names(pl.get("nodes"), index, pw)
            if not nodes:
                raise InstanceError("placement has no node", field=pw)
            idx = [index[nm] for nm in nodes]
            key = tuple(sorted(set(idx)))
            if len(key) != len(idx):
                raise InstanceError(f"node listed twice in {list(nodes)!r}", field=pw)
            if key in seen_sets:
                raise InstanceError(f"repeated placement {nodes!r}", field=pw)
            seen_sets.add(key)
            placements.append(Placement(nodes=key, prob=_as_prob(pl.get("p"), pw)))
        total = math.fsum(p.prob for p in placements)
        if abs(total - 1.0) > PROB_TOL:
            raise InstanceError(f"probabilities sum to {readable_sum(total)}, expected 1",
                                field=where)
        out.append(HuntObject(name=name, placements=tuple(placements)))
    return tuple(out)


def readable_sum(total: float) -> str:
    """``total`` for a message: 12 significant digits (``0.9``, not ``0.8999999999999999``),
    more (up to 17, exact) if those would print a sum that is not 1 as ``1``."""
    for digits in range(12, 18):
        text = f"{total:.{digits}g}"
        if total == 1.0 or float(text) != 1.0:
            return text
    return repr(total)


def _arrangements(
    raw: Any, objects: Sequence[HuntObject], index: Mapping[str, int]
) -> tuple[Arrangement, ...]:
    out: list[Arrangement] = []
    names = {o.name: k for k, o in enumerate(objects)}
    for a, arr in enumerate(_list(raw, "arrangements", "arrangements")):
        where = f"arrangements[{a}]"
        if not isinstance(arr, Mapping) or not isinstance(arr.get("placement"), Mapping):
            raise InstanceError("expected {'name': ..., 'placement': {object: node}}", field=where)
        name = str(arr.get("name", a))
        chosen = [-1] * len(objects)
        for obj_name, nodes in arr["placement"].items():
            if obj_name not in names:
                raise InstanceError(f"unknown object {obj_name!r}", field=f"{where} {name!r}")
            k = names[obj_name]
            nodes = _node_names(nodes, index, f"{where} {name!r}")
            want = {index[nm] for nm in nodes}
            pls = objects[k].placements
            # the placement with exactly these nodes, else (one node named) those holding it
            match = [j for j, p in enumerate(pls) if set(p.nodes) == want] or [
                j for j, p in enumerate(pls) if len(want) == 1 and want <= set(p.nodes)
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


def objects_dict(objects: Mapping[str, Mapping[Any, float]]) -> list[dict[str, Any]]:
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
