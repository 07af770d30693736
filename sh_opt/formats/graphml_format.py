"""Maps from networkx, and the GraphML format (``.graphml``, read and write).

A robot's topological map is usually a graph: places as nodes, traversable connections as
weighted edges. :func:`from_networkx` (``Instance.from_networkx``) turns one into a hunt,
:func:`to_networkx` (``Instance.to_networkx``) gives it back, and GraphML, the graph format
networkx, yEd, Gephi and ROS tools read and write, goes through the format registry::

    inst = sh_opt.read("map.graphml")            # one line
    sh_opt.write(inst, "map.graphml")

The graph
    ``nx.Graph``: two-way edges; ``nx.DiGraph``: one-way edges (a directed map, stored as
    ``{"type": "edges", "directed": true}`` costs); multigraphs keep the cheapest of parallel
    edges. Self-loops are ignored (they cannot shorten a path). Costs are the edge attribute
    ``weight`` (``weight=None``: every edge costs 1); an edge without it is refused, naming
    the edge. Travel costs are the metric closure, as for edges. Node names are ``str(node)``
    in the graph's node order; numeric ``x`` and ``y`` attributes on every node are kept as
    (display) coordinates.
The priors
    ``objects={name: {node: probability}}`` (a key that is not a node but a tuple or frozenset
    of nodes is a placement seen from all of them). Without ``objects``, they are read from
    the graph: the graph attribute ``objects`` (the ``objects`` list of the JSON format, or
    that list as a JSON string: exact, in order, any placement) or, on a map made by hand,
    the node attributes ``p_<object>`` (the probability that ``<object>`` is at that node;
    objects in order of first appearance). When both are present they must agree, node by
    node, so that an edit to one of them is not silently lost.
Graph attributes
    ``start`` (unless given), ``name``, ``costs`` (``"edges"`` by default; ``"matrix"`` or
    ``"euclidean"`` restore those cost forms, which :func:`to_networkx` records), and
    ``metadata`` and ``arrangements`` (JSON structures, or JSON strings in GraphML).

:func:`to_networkx` writes all of these: the edges (every pair for matrix and Euclidean
instances) with their ``weight``, ``x``/``y``, the ``p_<object>`` node attributes of every
single-node placement, and the graph attributes; so ``Instance.from_networkx(inst.to_networkx())
== inst`` and a GraphML file round-trips exactly (floats are written with ``repr``).
networkx is imported only when a graph is converted.
"""

from __future__ import annotations

import io
import json
import math
import numbers
from collections.abc import Hashable, Mapping
from typing import TYPE_CHECKING, Any

from ..errors import FormatError, InstanceError

if TYPE_CHECKING:
    import networkx as nx

    from ..instance import Instance

__all__ = ["from_networkx", "to_networkx", "loads", "dumps", "PRIOR_PREFIX"]

#: Node attribute prefix of a per-node prior: ``p_mug`` = P(mug is at this node).
PRIOR_PREFIX = "p_"
_JSON_ATTRS = ("objects", "metadata", "arrangements")


def _json_attr(graph: Any, key: str) -> Any:
    value = graph.graph.get(key)
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError as exc:
            raise InstanceError(f"graph attribute {key!r} is not valid JSON: {exc.msg}",
                                field=f"graph.{key}") from None
    return value


def _cost(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InstanceError(f"edge weight {value!r} is not a number", field=where)
    try:
        return float(value)
    except OverflowError:  # an int beyond float range: refused later as not finite
        return math.inf


def from_networkx(
    graph: nx.Graph,
    start: Hashable | None = None,
    objects: Mapping[str, Mapping[Any, float]] | None = None,
    *,
    weight: str | None = "weight",
    name: str | None = None,
) -> Instance:
    """A hunt instance from a networkx graph (see the module docstring for every rule).

    Parameters
    ----------
    graph : networkx.Graph, DiGraph, MultiGraph or MultiDiGraph
        The map.
    start : node, optional
        The start node (a node of the graph, or its name); default the graph attribute
        ``start``.
    objects : dict, optional
        ``{object name: {node: probability}}``; default from the graph's attributes.
    weight : str or None
        Edge attribute holding the travel cost (``None``: every edge costs 1).
    name : str, optional
        Instance name; default the graph attribute ``name``.

    Raises
    ------
    InstanceError
        Naming the node, edge or object at fault.
    """
    from ..instance import Instance

    names = [str(v) for v in graph.nodes]
    label = {v: str(v) for v in graph.nodes}
    order = {nm: i for i, nm in enumerate(names)}
    kind = graph.graph.get("costs", "edges")
    nodes: list[Any] = list(names)
    attrs = [graph.nodes[v] for v in graph.nodes]
    if attrs and all(_is_xy(a) for a in attrs):
        nodes = [{"name": nm, "x": float(a["x"]), "y": float(a["y"])}
                 for nm, a in zip(names, attrs, strict=True)]
    directed = graph.is_directed()
    best: dict[tuple[str, str], float] = {}
    for u, v, data in graph.edges(data=True):
        a, b = label[u], label[v]
        where = f"edge {a!r} {'->' if directed else '-'} {b!r}"
        if weight is None:
            c = 1.0
        elif weight not in data:
            raise InstanceError(f"has no {weight!r} attribute (give weight=None for unit "
                                "costs, or the attribute that holds the cost)", field=where)
        else:
            c = _cost(data[weight], where)
        if a == b:
            if not c >= 0:
                raise InstanceError(f"self-loop cost {c!r} is negative or not a number",
                                    field=where)
            continue  # a self-loop cannot shorten any path
        key = (a, b) if directed or order[a] < order[b] else (b, a)
        best[key] = min(c, best.get(key, math.inf))
    edges = [[a, b, c] for (a, b), c in best.items()]
    if kind == "matrix":
        idx = order
        m = [[0.0 if i == j else None for j in range(len(names))] for i in range(len(names))]
        for a, b, c in edges:
            m[idx[a]][idx[b]] = c
            if not directed:
                m[idx[b]][idx[a]] = c
        gaps = [(names[i], names[j]) for i, r in enumerate(m) for j, c in enumerate(r)
                if c is None]
        if gaps:
            raise InstanceError(f"graph attribute costs='matrix' needs an edge between every "
                                f"pair of nodes; missing {gaps[0][0]!r} -> {gaps[0][1]!r}",
                                field="graph.costs")
        costs: dict[str, Any] = {"type": "matrix", "matrix": m}
    elif kind == "euclidean":
        costs = {"type": "euclidean"}
    elif kind == "edges":
        costs = {"type": "edges", "edges": edges}
        if directed:
            costs["directed"] = True
    else:
        raise InstanceError(f"unknown cost form {kind!r}; expected edges, matrix or "
                            "euclidean", field="graph.costs")
    if start is None:
        start = graph.graph.get("start")
        if start is None:
            raise InstanceError("no start node: give start=, or the graph attribute 'start'",
                                field="start")
    start_name = label.get(start, str(start)) if isinstance(start, Hashable) else str(start)
    data = {
        "name": name if name is not None else str(graph.graph.get("name", "")),
        "nodes": nodes,
        "start": start_name,
        "costs": costs,
        "objects": _objects(graph, label, objects),
    }
    for key in ("metadata", "arrangements"):
        value = _json_attr(graph, key)
        if value is not None:
            data[key] = value
    return Instance.from_dict(data)


def _is_xy(a: Mapping[str, Any]) -> bool:
    return all(isinstance(a.get(k), (int, float)) and not isinstance(a.get(k), bool)
               for k in ("x", "y"))


def _placement_nodes(key: Any, label: Mapping[Any, str], where: str) -> list[str]:
    if key in label:
        return [label[key]]
    if isinstance(key, (tuple, frozenset, set, list)):
        out = []
        for v in key:
            if v not in label and str(v) not in label.values():
                raise InstanceError(f"unknown node {v!r}", field=where)
            out.append(label.get(v, str(v)))
        return out
    if str(key) in label.values():
        return [str(key)]
    raise InstanceError(f"unknown node {key!r}", field=where)


def _objects(graph: Any, label: Mapping[Any, str],
             objects: Mapping[str, Mapping[Any, float]] | None) -> list[dict[str, Any]]:
    if objects is not None:
        if not isinstance(objects, Mapping):
            raise InstanceError(f"expected {{object: {{node: probability}}}}, got {objects!r}",
                                field="objects")
        out = []
        for obj, dist in objects.items():
            if not isinstance(dist, Mapping):
                raise InstanceError(f"expected {{node: probability}}, got {dist!r}",
                                    field=f"object {obj!r}")
            out.append({"name": str(obj), "placements": [
                {"nodes": _placement_nodes(k, label, f"object {obj!r}"), "p": p}
                for k, p in dist.items()]})
        return out
    per_node: dict[str, list[tuple[str, Any]]] = {}
    for v in graph.nodes:
        for key, p in graph.nodes[v].items():
            if isinstance(key, str) and key.startswith(PRIOR_PREFIX) and len(key) > 2:
                per_node.setdefault(key[len(PRIOR_PREFIX):], []).append((label[v], p))
    stored = _json_attr(graph, "objects")
    if stored is None:
        if not per_node:
            raise InstanceError("no objects: give objects=, node attributes "
                                f"'{PRIOR_PREFIX}<object>' or the graph attribute 'objects'",
                                field="objects")
        return [{"name": obj, "placements": [{"nodes": [v], "p": p} for v, p in pairs]}
                for obj, pairs in per_node.items()]
    if not isinstance(stored, list):
        raise InstanceError(f"expected a list of objects, got {stored!r}", field="graph.objects")
    _agree(stored, per_node)
    return stored


def _agree(stored: list[Any], per_node: Mapping[str, list[tuple[str, Any]]]) -> None:
    """The node attributes ``p_<object>`` say what the graph's ``objects`` say."""
    singles: dict[str, dict[str, Any]] = {}
    for o in stored:
        if isinstance(o, Mapping) and isinstance(o.get("placements"), list):
            singles[str(o.get("name"))] = {
                pl["nodes"][0]: pl.get("p") for pl in o["placements"]
                if isinstance(pl, Mapping) and isinstance(pl.get("nodes"), list)
                and len(pl["nodes"]) == 1}
    if not per_node:
        return
    for obj, pairs in per_node.items():
        if obj not in singles:
            raise InstanceError(f"node {pairs[0][0]!r} has '{PRIOR_PREFIX}{obj}', but the graph "
                                f"attribute 'objects' has no object {obj!r}", field="objects")
        given = dict(pairs)
        for node in singles[obj]:
            if node not in given:
                raise InstanceError(f"object {obj!r} may be at node {node!r} (graph attribute "
                                    f"'objects'), but that node has no '{PRIOR_PREFIX}{obj}'",
                                    field="objects")
        for node, p in given.items():
            if singles[obj].get(node) != p:
                raise InstanceError(f"node {node!r} has {PRIOR_PREFIX}{obj}={p!r}, but the "
                                    "graph attribute 'objects' gives "
                                    f"{singles[obj].get(node)!r}", field="objects")
    for obj in singles:
        if obj not in per_node and singles[obj]:
            raise InstanceError(f"object {obj!r} has no '{PRIOR_PREFIX}{obj}' node attributes, "
                                "though other objects do", field="objects")


def to_networkx(inst: Instance) -> nx.Graph:
    """The instance as a networkx graph (``DiGraph`` for a directed map), round-tripping
    through :func:`from_networkx`; see the module docstring for the attributes."""
    import networkx as nx

    g: nx.Graph = nx.DiGraph() if inst.is_directed else nx.Graph()
    d = inst.to_dict()
    g.graph.update(name=inst.name, start=inst.nodes[inst.start], costs=inst.cost_kind,
                   objects=d["objects"])
    if "metadata" in d:
        g.graph["metadata"] = d["metadata"]
    if "arrangements" in d:
        g.graph["arrangements"] = d["arrangements"]
    for i, nm in enumerate(inst.nodes):
        attrs: dict[str, Any] = {}
        if inst.coords is not None:
            attrs.update(x=float(inst.coords[i, 0]), y=float(inst.coords[i, 1]))
        g.add_node(nm, **attrs)
    for o in inst.objects:
        for p in o.placements:
            if len(p.nodes) == 1:
                g.nodes[inst.nodes[p.nodes[0]]][f"{PRIOR_PREFIX}{o.name}"] = p.prob
    n = inst.n_nodes
    direct = inst.direct
    for i in range(n):
        for j in range(n) if inst.is_directed else range(i + 1, n):
            if i != j and math.isfinite(direct[i, j]):
                g.add_edge(inst.nodes[i], inst.nodes[j], weight=float(direct[i, j]))
    return g


def loads(text: str, source: str = "<string>") -> Instance:
    """Read GraphML text (costs in the edge attribute ``weight``).

    Raises
    ------
    FormatError
        Invalid XML or GraphML, with the line where the parser can tell.
    InstanceError
        Invalid map or priors, naming the node, edge or object.
    """
    import networkx as nx

    try:
        graph = nx.parse_graphml(text)
    except Exception as exc:  # noqa: BLE001  (a third-party parser: any failure is the file's)
        line = getattr(exc, "position", (None,))[0] if hasattr(exc, "position") else None
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if line is None:  # well-formed XML: a value networkx could not convert; find it
            located = _bad_typed_value(text)
            if located is not None:
                line, msg = located
        raise FormatError(f"invalid GraphML: {msg}", path=source, line=line) from None
    try:
        return from_networkx(graph)
    except InstanceError as exc:
        raise exc.located(path=source) from None


_CASTS: dict[str, Any] = {"int": int, "long": int, "float": float, "double": float,
                          "boolean": lambda v: {"true": 1, "false": 0, "1": 1, "0": 0}[v.lower()]}


def _bad_typed_value(text: str) -> tuple[int, str] | None:
    """The line and description of the first ``<data>`` value that its key's ``attr.type``
    cannot read (networkx's own error names neither), or ``None``."""
    from xml.parsers import expat

    keys: dict[str, tuple[str, str]] = {}
    where: list[str] = []
    found: list[tuple[int, str]] = []
    current: dict[str, Any] = {}
    parser = expat.ParserCreate(namespace_separator=" ")

    def start(tag: str, attrs: dict[str, str]) -> None:
        name = tag.rsplit(" ", 1)[-1]
        if name == "key":
            keys[attrs.get("id", "")] = (attrs.get("attr.name", ""), attrs.get("attr.type", ""))
        elif name == "node":
            where.append(f"node {attrs.get('id')!r}")
        elif name == "edge":
            where.append(f"edge {attrs.get('source')!r} - {attrs.get('target')!r}")
        elif name == "data":
            current.update(key=attrs.get("key", ""), line=parser.CurrentLineNumber, text=[])

    def chars(data: str) -> None:
        if "text" in current:
            current["text"].append(data)

    def end(tag: str) -> None:
        name = tag.rsplit(" ", 1)[-1]
        if name in ("node", "edge") and where:
            where.pop()
        elif name == "data" and "text" in current and not found:
            attr, kind = keys.get(current["key"], ("", ""))
            value = "".join(current.pop("text")).strip()
            cast = _CASTS.get(kind)
            try:
                if cast is not None:
                    cast(value)
            except (ValueError, KeyError):
                owner = where[-1] if where else "graph"
                found.append((current["line"], f"{owner}: attribute {attr or current['key']!r} "
                                               f"({kind}) cannot be read from {value!r}"))

    parser.StartElementHandler, parser.EndElementHandler = start, end
    parser.CharacterDataHandler = chars
    try:
        parser.Parse(text, True)
    except expat.ExpatError:
        return None
    return found[0] if found else None


def dumps(instance: Instance) -> str:
    """GraphML text of :func:`to_networkx` (structured graph attributes as JSON strings)."""
    import networkx as nx

    g = to_networkx(instance)
    for key in _JSON_ATTRS:
        if key in g.graph:
            g.graph[key] = json.dumps(g.graph[key], separators=(",", ":"))
    buf = io.BytesIO()
    nx.write_graphml_xml(g, buf, encoding="utf-8", prettyprint=True)
    return buf.getvalue().decode("utf-8")
