"""The paper simulator's ``.dat`` world format: reader and writer.

Reading is two steps: :func:`~sh_opt.formats.dat_parse.parse` turns the text into the plain
structure of :meth:`Instance.from_dict` with the line of each field, then the one builder
validates it; an :class:`~sh_opt.errors.InstanceError` from the builder is given back the line
of the field it names, so every error reads ``file:line: ...``.

Two formats are registered: ``dat`` (extension ``.dat``; writes the ``bwi.dat`` variant, the
paper simulator's own) and ``dat-exp`` (no extension; writes the later ``exp.dat`` variant
with ``!`` markers, ``[start]``, ``[obj]`` and ``[hunt]``). Both read either variant. What the
format cannot say (name, metadata, node order, cost kind, coordinates, arrangement name) is
written as ``#@`` directive comments, which the paper's simulator skips; what it cannot hold
at all (several arrangements, one-way costs, a node without edges, names with blanks) is
refused with a :class:`~sh_opt.errors.FormatError`.

Examples
--------
>>> from sh_opt.formats.dat_format import loads
>>> inst = loads("[map]\\na* b 2\\n[distr]\\nmug b 1/2 a 1/2\\n")
>>> inst.nodes, inst.objects[0].placements[0].prob
(('a', 'b'), 0.5)
"""

from __future__ import annotations

import json
import math
from pathlib import PurePath

import numpy as np

from ..errors import FormatError, InstanceError
from ..instance import Instance
from .dat_parse import is_number_token, parse

__all__ = ["loads", "dumps", "dumps_exp"]

_REL_TOL = 1e-9


def loads(text: str, source: str = "<string>") -> Instance:
    """Parse ``.dat`` text into a validated instance.

    Parameters
    ----------
    text : str
        The file content.
    source : str
        The file name, used in error messages and as the default instance name.

    Raises
    ------
    FormatError
        Malformed line, unknown section, repeated start ... (with the line).
    InstanceError
        Invalid values (probabilities, costs, unknown or unreachable nodes ...), with the line
        of the field at fault.
    """
    parsed = parse(text, source)
    data = parsed.data
    if "name" not in data:
        data["name"] = "" if source.startswith("<") else PurePath(source).stem
    try:
        inst = Instance.from_dict(data)
    except InstanceError as exc:
        raise exc.located(path=source, line=parsed.line_of(exc.field)) from None
    if inst.cost_kind == "euclidean":
        for no, a, b, cost in parsed.edges:
            d = inst.direct[inst.node_index[a], inst.node_index[b]]
            if not math.isclose(cost, d, rel_tol=_REL_TOL, abs_tol=1e-12):
                raise FormatError(f"edge {a!r} - {b!r} has cost {cost!r}, but the coordinates "
                                  f"give {float(d)!r}", path=source, line=no)
    return inst


# ---------------------------------------------------------------------- writing
def _check_names(inst: Instance) -> None:
    for kind, names in (("node", inst.nodes), ("object", [o.name for o in inst.objects])):
        for name in names:
            bad = (not name or any(c.isspace() for c in name) or name[0] in "#[" or "*" in name
                   or name == "!" or (kind == "node" and is_number_token(name)))
            if bad:
                raise FormatError(f"{kind} name {name!r} cannot be written to .dat (names must "
                                  "be non-empty, without blanks or '*', not start with '#' or "
                                  "'[', and node names must not read as numbers)")


def _edges(inst: Instance) -> list[tuple[int, int, float]]:
    d = inst.direct
    if not np.array_equal(d, d.T):
        i, j = map(int, np.argwhere(d != d.T)[0])
        raise FormatError(f"costs are not symmetric ({inst.nodes[i]!r} -> {inst.nodes[j]!r} is "
                          f"{float(d[i, j])!r}, back is {float(d[j, i])!r}); .dat edges are "
                          "two-way")
    n = inst.n_nodes
    edges = [(i, j, float(d[i, j])) for i in range(n) for j in range(i + 1, n)
             if np.isfinite(d[i, j])]
    touched = {i for e in edges for i in e[:2]}
    lonely = [inst.nodes[i] for i in range(n) if i not in touched]
    if lonely:
        raise FormatError(f"node {lonely[0]!r} has no edge; .dat lists nodes only through "
                          "[map] edges")
    return edges


def _header(inst: Instance, edges: list[tuple[int, int, float]]) -> list[str]:
    if len(inst.arrangements) > 1:
        raise FormatError(f"instance has {len(inst.arrangements)} arrangements; the .dat [arr] "
                          "section holds one (write JSON to keep them all)")
    out = ["# scavenger-hunt world written by sh_opt; '#@' lines keep what the format cannot",
           f"#@name {json.dumps(inst.name)}", f"#@objects {inst.n_objects}"]
    if inst.metadata:
        out.append(f"#@metadata {json.dumps(dict(inst.metadata), sort_keys=True)}")
    seen = list(dict.fromkeys(k for i, j, _ in edges for k in (i, j)))
    if seen != list(range(inst.n_nodes)):
        out.append("#@nodes " + " ".join(inst.nodes))
    if inst.cost_kind != "edges":
        out.append(f"#@costs {inst.cost_kind}")
    if inst.coords is not None:
        out += [f"#@coords {n} {float(x)!r} {float(y)!r}"
                for n, (x, y) in zip(inst.nodes, inst.coords, strict=True)]
    if inst.arrangements:
        out.append(f"#@arr-name {json.dumps(inst.arrangements[0].name)}")
    return out


def _write(inst: Instance, exp: bool) -> str:
    _check_names(inst)
    edges = _edges(inst)
    out = _header(inst, edges)
    ids = [f"i{k}" for k in range(inst.n_objects)] if exp else [o.name for o in inst.objects]
    out.append("[map]")
    starred = exp
    for i, j, c in edges:
        a, b = inst.nodes[i], inst.nodes[j]
        if not starred and inst.start in (i, j):
            a, b = (a + "*", b) if i == inst.start else (a, b + "*")
            starred = True
        out.append(f"{a} {b} {c!r}" + (" !" if exp else ""))
    if exp:
        out += ["", "[start]", inst.nodes[inst.start], "", "[obj]"]
        out += [f"{i} {o.name}" for i, o in zip(ids, inst.objects, strict=True)]
    out += ["", "[distr]"]
    for ident, o in zip(ids, inst.objects, strict=True):
        parts = [ident]
        for p in o.placements:
            parts += [inst.nodes[n] for n in p.nodes] + [repr(float(p.prob))]
        out.append(" ".join(parts))
    if exp:
        out += ["", "[hunt]"] + [o.name for o in inst.objects]
    if inst.arrangements:
        out += ["", "[arr]"]
        for ident, o, j in zip(ids, inst.objects, inst.arrangements[0].placement, strict=True):
            out.append(" ".join([ident] + [inst.nodes[n] for n in o.placements[j].nodes]))
    return "\n".join(out) + "\n"


def dumps(instance: Instance) -> str:
    """Write the ``bwi.dat`` variant (``*`` marks the start).

    Raises
    ------
    FormatError
        If the instance holds what the format cannot (see the module docstring).
    """
    return _write(instance, exp=False)


def dumps_exp(instance: Instance) -> str:
    """Write the ``exp.dat`` variant (``!`` markers, ``[start]``, ``[obj]``, ``[hunt]``)."""
    return _write(instance, exp=True)

