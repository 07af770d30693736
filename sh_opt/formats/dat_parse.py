"""Parse the paper simulator's ``.dat`` world format into a plain dict, keeping line numbers.

The format (``bwi_scavenger/scripts/absim`` of the paper's simulator) is a list of sections:

``[map]``
    ``a b cost`` lines, undirected edges; ``*`` after a node name marks the start. The later
    variant (``exp.dat``) ends each edge with ``!`` (its simulator's "two-way" marker; one-way
    edges are not supported here, so a file must mark either all edges or none).
``[start]``
    (later variant) the start node, one line; instead of ``*``.
``[obj]``
    (later variant) ``id name`` lines: ``[distr]`` and ``[arr]`` may use the id, the instance
    uses the name.
``[distr]``
    ``obj loc p loc p ...``; a probability may be a fraction ``a/b``; several locations before
    one probability form one placement (the object is visible from all of them at once).
``[hunt]``
    (later variant) the names of the objects to hunt, one a line; the others are dropped.
``[arr]``
    ``obj loc [loc ...]`` lines: one fixed arrangement.

Lines whose first non-blank character is ``#`` are comments. Comments of the form
``#@key value`` are *directives* written by sh_opt to keep what the format cannot say (name,
metadata, node order, cost kind, coordinates, arrangement name, the number of objects); the
paper's simulator ignores them as comments. :func:`parse` returns the structure of
:meth:`Instance.from_dict` and a map from each of its fields to the line it came from.

Truncation. The format has no end marker, so a file cut at a line boundary inside its last
section still parses. What the format itself declares is checked: an object declared in
``[obj]`` (later variant) must have a ``[distr]`` line unless a ``[hunt]`` section leaves it
out, so a file cut inside ``[distr]`` is refused. A ``[hunt]`` list cut short cannot be told
from a hunt of fewer objects, and the ``bwi.dat`` variant declares no count at all, so files
written by sh_opt carry ``#@objects K`` in their header (the number of hunted objects), and
a file with that directive and another number of objects is refused; a file whose
``#@arr-name`` names an arrangement must have its ``[arr]`` section. A cut inside ``[map]``
leaves no ``[distr]`` (no objects) and a cut inside ``[arr]`` leaves an object unplaced: both
are refused by the builder.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from typing import Any

from ..errors import FormatError

__all__ = ["Parsed", "parse", "SECTIONS", "DIRECTIVES", "is_number_token"]

SECTIONS = ("map", "start", "obj", "distr", "hunt", "arr")
DIRECTIVES = ("name", "metadata", "nodes", "costs", "coords", "arr-name", "objects")

_NUMBER = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|[+-]?(nan|inf|infinity)", re.I)


def is_number_token(token: str) -> bool:
    """Whether a token reads as a number or an ``a/b`` fraction (so it cannot name a node)."""
    parts = token.split("/")
    return len(parts) <= 2 and all(_NUMBER.fullmatch(p) for p in parts)


@dataclass
class Parsed:
    """Result of :func:`parse`.

    Attributes
    ----------
    data
        The plain structure accepted by :meth:`Instance.from_dict`.
    lines
        Field of ``data`` (as :class:`~sh_opt.errors.InstanceError` names it) -> line number.
    edges
        The ``[map]`` edges as ``(line, a, b, cost)``.
    """

    data: dict[str, Any]
    lines: dict[str, int] = field(default_factory=dict)
    edges: list[tuple[int, str, str, float]] = field(default_factory=list)

    def line_of(self, where: str | None) -> int | None:
        """The line of a field, or of its longest known prefix (``None`` if unknown)."""
        while where:
            if where in self.lines:
                return self.lines[where]
            cut = max(where.rfind(" "), where.rfind("."), where.rfind("["))
            where = where[:cut] if cut > 0 else ""
        return None


class _Reader:
    """One pass over the text, then the sections in dependency order."""

    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.sections: dict[str, list[tuple[int, list[str]]]] = {s: [] for s in SECTIONS}
        self.headers: dict[str, int] = {}
        self.directives: dict[str, tuple[int, str]] = {}
        self.coords: list[tuple[int, list[str]]] = []
        self.parsed = Parsed({})
        self._split(text)

    def fail(self, line: int | None, message: str) -> FormatError:
        return FormatError(message, path=self.source, line=line)

    # ------------------------------------------------------------------ lexing
    def _split(self, text: str) -> None:
        current: str | None = None
        for no, raw in enumerate(text.split("\n"), start=1):
            line = raw.strip()
            if not line:
                continue
            if line.startswith("#@"):
                self._directive(no, line[2:])
            elif line.startswith("#"):
                continue
            elif line.startswith("["):
                m = re.fullmatch(r"\[\s*([^\]\s]*)\s*\]", line)
                if m is None:
                    raise self.fail(no, f"malformed section header {line!r}")
                current = m.group(1)
                if current not in SECTIONS:
                    known = ", ".join(f"[{s}]" for s in SECTIONS)
                    raise self.fail(no, f"unknown section {line!r}; known sections: {known}")
                self.headers.setdefault(current, no)
            elif current is None:
                raise self.fail(no, f"line {line!r} is outside any section; expected [map] first")
            else:
                self.sections[current].append((no, line.split()))

    def _directive(self, no: int, body: str) -> None:
        key, _, value = body.strip().partition(" ")
        if key not in DIRECTIVES:
            raise self.fail(no, f"unknown directive '#@{key}'; known: {', '.join(DIRECTIVES)}")
        if key == "coords":
            self.coords.append((no, value.split()))
        elif key in self.directives:
            raise self.fail(no, f"repeated directive '#@{key}' (first at line "
                                f"{self.directives[key][0]})")
        else:
            self.directives[key] = (no, value.strip())

    def _json(self, key: str, kind: type) -> Any:
        no, value = self.directives[key]
        try:
            out = json.loads(value)
        except json.JSONDecodeError as exc:
            raise self.fail(no, f"'#@{key}' value is not valid JSON: {exc.msg}") from None
        if not isinstance(out, kind):
            raise self.fail(no, f"'#@{key}' expects a JSON {kind.__name__}, got {value!r}")
        return out

    # ------------------------------------------------------------------ sections
    def parse(self) -> Parsed:
        data = self.parsed.data
        lines = self.parsed.lines
        if "name" in self.directives:
            data["name"] = self._json("name", str)
        nodes, edges = self._map()
        self.parsed.edges = edges
        nodes = self._node_order(nodes)
        data["nodes"] = self._nodes(nodes)
        data["start"] = self._start(set(nodes))
        data["costs"] = self._costs(nodes, edges)
        labels = self._labels()
        data["objects"] = self._objects(set(nodes), labels)
        self._check_counts(data["objects"], labels)
        arr = self._arrangement(set(nodes), labels, {o["name"] for o in data["objects"]})
        if arr is not None:
            data["arrangements"] = [arr]
            lines["arrangements[0]"] = self.headers["arr"]
            lines[f"arrangements[0] {arr['name']!r}"] = self.headers["arr"]
        if "metadata" in self.directives:
            data["metadata"] = self._json("metadata", dict)
        if "costs" in self.directives:
            lines["costs.type"] = self.directives["costs"][0]
        return self.parsed

    def _map(self) -> tuple[list[str], list[tuple[int, str, str, float]]]:
        nodes: dict[str, None] = {}
        edges = []
        two_way: bool | None = None
        self.stars: list[tuple[str, int]] = []
        for no, tok in self.sections["map"]:
            marked = len(tok) == 4 and tok[3] == "!"
            if len(tok) not in (3, 4) or (len(tok) == 4 and not marked):
                raise self.fail(no, f"malformed edge {' '.join(tok)!r}; expected 'a b cost' "
                                    "or 'a b cost !'")
            if two_way is None:
                two_way = marked
            elif marked != two_way:
                raise self.fail(no, "edge marked '!' and edge not marked in one file; one-way "
                                    "edges are not supported, mark all edges or none")
            ends = []
            for t in tok[:2]:
                name = t[:-1] if t.endswith("*") else t
                if not name or "*" in name:
                    raise self.fail(no, f"malformed node name {t!r}")
                if t.endswith("*"):
                    self.stars.append((name, no))
                ends.append(name)
                nodes.setdefault(name, None)
            try:
                cost = float(tok[2])
            except ValueError:
                raise self.fail(no, f"edge cost {tok[2]!r} is not a number") from None
            edges.append((no, ends[0], ends[1], cost))
        return list(nodes), edges

    def _node_order(self, nodes: list[str]) -> list[str]:
        if "nodes" not in self.directives:
            return nodes
        no, value = self.directives["nodes"]
        order = value.split()
        if sorted(order) != sorted(nodes) or len(set(order)) != len(order):
            raise self.fail(no, f"'#@nodes' lists {order!r}, but [map] has the nodes {nodes!r}")
        return order

    def _nodes(self, nodes: list[str]) -> list[Any]:
        if not self.coords:
            return list(nodes)
        xy: dict[str, tuple[float, float]] = {}
        for no, tok in self.coords:
            if len(tok) != 3:
                raise self.fail(no, f"malformed '#@coords' {' '.join(tok)!r}; expected "
                                    "'#@coords node x y'")
            if tok[0] not in nodes:
                raise self.fail(no, f"'#@coords' for unknown node {tok[0]!r}")
            try:
                xy[tok[0]] = (float(tok[1]), float(tok[2]))
            except ValueError:
                raise self.fail(no, f"coordinates {tok[1]!r} {tok[2]!r} are not numbers") from None
            self.parsed.lines[f"nodes[{nodes.index(tok[0])}]"] = no
        missing = [n for n in nodes if n not in xy]
        if missing:
            raise self.fail(self.coords[0][0], f"'#@coords' missing for nodes {missing!r}")
        return [{"name": n, "x": xy[n][0], "y": xy[n][1]} for n in nodes]

    def _start(self, nodes: set[str]) -> str | None:
        given = list(self.stars)
        for no, tok in self.sections["start"]:
            if len(tok) != 1:
                raise self.fail(no, f"malformed [start] line {' '.join(tok)!r}; expected one node")
            if tok[0] not in nodes:
                raise self.fail(no, f"start node {tok[0]!r} is not a node of [map]")
            given.append((tok[0], no))
        if len(given) > 1:
            (first, l1), (second, l2) = given[:2]
            raise self.fail(l2, f"repeated start: {second!r} here, {first!r} at line {l1}; "
                                "give exactly one ('*' in [map] or one [start] line)")
        if not given:
            return None  # from_dict reports the missing start
        self.parsed.lines["start"] = given[0][1]
        return given[0][0]

    def _costs(self, nodes: list[str], edges: list[tuple[int, str, str, float]]) -> dict:
        kind = self.directives.get("costs", (0, "edges"))[1]
        lines = self.parsed.lines
        if kind == "matrix":
            pos = {n: i for i, n in enumerate(nodes)}
            m = [[0.0 if i == j else None for j in range(len(nodes))] for i in range(len(nodes))]
            for no, a, b, c in edges:
                i, j = pos[a], pos[b]
                if i == j or m[i][j] is not None:
                    raise self.fail(no, f"repeated or self edge {a!r} - {b!r} in a matrix file")
                m[i][j] = m[j][i] = c
                lines[f"costs.matrix[{i}][{j}]"] = lines[f"costs.matrix[{j}][{i}]"] = no
            gaps = [(nodes[i], nodes[j]) for i, r in enumerate(m) for j, v in enumerate(r)
                    if v is None]
            if gaps:
                raise self.fail(self.directives["costs"][0], "'#@costs matrix' needs an edge "
                                f"between every pair of nodes; missing {gaps[0]!r}")
            return {"type": "matrix", "matrix": m}
        for e, (no, *_rest) in enumerate(edges):
            lines[f"costs.edges[{e}]"] = no
        if kind == "euclidean":
            return {"type": "euclidean"}
        if kind != "edges":
            return {"type": kind}  # from_dict names the known kinds
        return {"type": "edges", "edges": [[a, b, c] for _, a, b, c in edges]}

    def _labels(self) -> dict[str, str]:
        labels: dict[str, str] = {}
        first: dict[str, int] = {}
        for no, tok in self.sections["obj"]:
            if len(tok) != 2:
                raise self.fail(no, f"malformed [obj] line {' '.join(tok)!r}; expected 'id name'")
            ident, name = tok
            if ident in labels:
                raise self.fail(no, f"object id {ident!r} declared twice (first at line "
                                    f"{first[ident]})")
            labels[ident] = name
            first[ident] = no
        return labels

    def _object_name(self, token: str, labels: dict[str, str], no: int) -> str:
        """The object an [obj] id names (ids first, as the simulator reads them), or a name."""
        if token in labels:
            return labels[token]
        if not labels or token in labels.values():
            return token
        raise self.fail(no, f"object {token!r} is not declared in [obj]")

    def _objects(self, nodes: set[str], labels: dict[str, str]) -> list[dict[str, Any]]:
        objects = []
        for no, tok in self.sections["distr"]:
            name = self._object_name(tok[0], labels, no)
            placements = []
            i = 1
            while i < len(tok):
                locs = []
                while i < len(tok) and tok[i] in nodes:
                    locs.append(tok[i])
                    i += 1
                if i == len(tok):
                    raise self.fail(no, f"object {name!r}: locations {locs!r} have no "
                                        "probability after them")
                if not is_number_token(tok[i]):
                    raise self.fail(no, f"object {name!r}: unknown node {tok[i]!r} (not in "
                                        "[map], and not a probability)")
                if not locs:
                    raise self.fail(no, f"object {name!r}: probability {tok[i]!r} has no "
                                        "location before it")
                placements.append({"nodes": locs, "p": tok[i]})
                i += 1
            self._object_lines(len(objects), name, no)
            objects.append({"name": name, "placements": placements})
        return self._hunt(objects)

    def _check_counts(self, objects: list[dict[str, Any]], labels: dict[str, str]) -> None:
        """What the file declares against what it holds (a file cut at a line boundary)."""
        described = {self._object_name(tok[0], labels, no) for no, tok in self.sections["distr"]}
        hunted = {tok[0] for _, tok in self.sections["hunt"] if tok}
        for no, tok in self.sections["obj"]:
            name = tok[1]
            if name not in described and (not self.headers.get("hunt") or name in hunted):
                raise self.fail(no, f"object {name!r} is declared in [obj] but has no [distr] "
                                    "line (is the file truncated?)")
        if "objects" in self.directives:
            no, value = self.directives["objects"]
            if not value.isdigit():
                raise self.fail(no, f"'#@objects' expects a count of objects, got {value!r}")
            if int(value) != len(objects):
                raise self.fail(no, f"'#@objects' declares {int(value)} objects, but the file "
                                    f"describes {len(objects)} (is the file truncated?)")

    def _object_lines(self, k: int, name: str, no: int) -> None:
        for key in (f"objects[{k}]", f"object {name!r}", f"objects[{k}] {name!r}"):
            self.parsed.lines.setdefault(key, no)

    def _hunt(self, objects: list[dict[str, Any]]) -> list[dict[str, Any]]:
        if not self.headers.get("hunt"):
            return objects
        wanted: dict[str, int] = {}
        for no, tok in self.sections["hunt"]:
            if len(tok) != 1:
                raise self.fail(no, f"malformed [hunt] line {' '.join(tok)!r}; expected one name")
            if tok[0] in wanted:
                raise self.fail(no, f"object {tok[0]!r} listed twice in [hunt]")
            if tok[0] not in {o["name"] for o in objects}:
                raise self.fail(no, f"object {tok[0]!r} in [hunt] has no [distr] line")
            wanted[tok[0]] = no
        kept = [o for o in objects if o["name"] in wanted]
        old = dict(self.parsed.lines)
        for key in [k for k in old if k.startswith("object")]:
            del self.parsed.lines[key]
        for k, o in enumerate(kept):
            self._object_lines(k, o["name"], old[f"object {o['name']!r}"])
        return kept

    def _arrangement(self, nodes: set[str], labels: dict[str, str],
                     objects: set[str]) -> dict[str, Any] | None:
        if "arr" not in self.headers:
            if "arr-name" in self.directives:
                raise self.fail(self.directives["arr-name"][0], "'#@arr-name' names an "
                                "arrangement, but the file has no [arr] section (is the file "
                                "truncated?)")
            return None
        name = self._json("arr-name", str) if "arr-name" in self.directives else "arr"
        placement: dict[str, list[str]] = {}
        for no, tok in self.sections["arr"]:
            if len(tok) < 2:
                raise self.fail(no, f"malformed [arr] line {' '.join(tok)!r}; expected 'obj loc'")
            obj = self._object_name(tok[0], labels, no)
            if obj not in objects:
                raise self.fail(no, f"[arr] names object {tok[0]!r}, which is not hunted")
            if obj in placement:
                raise self.fail(no, f"object {obj!r} placed twice in [arr]")
            for loc in tok[1:]:
                if loc not in nodes:
                    raise self.fail(no, f"[arr] places {obj!r} at unknown node {loc!r}")
            placement[obj] = tok[1:]
        return {"name": name, "placement": placement}


def parse(text: str, source: str = "<string>") -> Parsed:
    """Parse ``.dat`` text into the plain structure of :meth:`Instance.from_dict`.

    Raises
    ------
    FormatError
        For what only the text can tell (malformed line, unknown section, two starts ...),
        with the file and line. Errors in the values are left to the builder.
    """
    return _Reader(text, source).parse()
