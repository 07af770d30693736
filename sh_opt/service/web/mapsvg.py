"""An environment's knowledge base drawn as its map: a server-rendered SVG.

Decisions (written down here, once):

* **Node positions.** The instance's coordinates when it has them (``euclidean`` instances).
  Otherwise classical multidimensional scaling of the metric closure ``Instance.cost``: the two
  leading eigenvectors of the doubly centred squared-distance matrix. It is deterministic
  (signs fixed so that each axis's largest-magnitude entry is positive), needs no seed, and,
  unlike a spring layout, places nodes at distances that reflect travel costs. Where the
  distances are degenerate (one node, all costs zero) the nodes go on a circle in node order.
* **Per-node probability** of an object (given by the caller: the knowledge base's) is the
  probability that the object is visible from the node; a placement spanning several nodes
  gives each of them its probability, so one object's numbers can sum to more than 1.
* **Drawing.** Area proportional to the probability (radius ∝ sqrt p), colour on a light-to-dark
  blue-green ramp by p; a ring marks the start; edges are drawn for maps given as edges
  (a complete graph would only be clutter). Proofs mark their node with a dot coloured as in the
  paper's workflow (appendix A, stages F and I): blue unverified, green verified; rejected
  proofs are drawn grey. Every node carries ``data-node`` and ``data-p`` attributes and a
  ``<title>``, so a person hovering and a test reading the page see the same number.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from html import escape

import numpy as np

from ...instance import Instance

__all__ = ["node_positions", "render_map", "MapStyle", "PROOF_COLOURS"]

PROOF_COLOURS = {"unverified": "#1f6fd1", "verified": "#1a9e3f", "rejected": "#9a9a9a"}


@dataclass(frozen=True)
class MapStyle:
    """Sizes of the drawing, in SVG user units."""

    width: float = 560.0
    height: float = 420.0
    margin: float = 48.0
    r_min: float = 5.0
    r_max: float = 26.0


def _circle(n: int) -> np.ndarray:
    t = 2 * np.pi * np.arange(n) / max(n, 1) + np.pi / 2
    return np.column_stack([np.cos(t), np.sin(t)])


def _mds(dist: np.ndarray) -> np.ndarray | None:
    n = dist.shape[0]
    if n < 2 or not np.all(np.isfinite(dist)):
        return None
    d2 = dist**2
    j = np.eye(n) - np.ones((n, n)) / n
    b = -0.5 * j @ d2 @ j
    b = (b + b.T) / 2
    vals, vecs = np.linalg.eigh(b)
    order = np.argsort(vals)[::-1][:2]
    vals, vecs = vals[order], vecs[:, order]
    if vals[0] <= 1e-12 * max(1.0, float(np.abs(d2).max())):
        return None
    pos = vecs * np.sqrt(np.clip(vals, 0.0, None))
    if pos.shape[1] < 2:
        pos = np.column_stack([pos, np.zeros(n)])
    for k in range(2):
        col = pos[:, k]
        if col[np.argmax(np.abs(col))] < 0:
            pos[:, k] = -col
    return pos


def node_positions(instance: Instance) -> dict[str, tuple[float, float]]:
    """Positions of the nodes in the unit square (y grows downwards, as in SVG).

    Coordinates if the instance has them, else classical MDS of its metric closure, else a
    circle (see the module docstring). The aspect ratio is kept: the longer side spans 0..1,
    the shorter one starts at 0.

    Examples
    --------
    >>> inst = Instance.from_coords({"a": (0, 0), "b": (2, 0), "c": (2, 1)}, {"m": {"b": 1}})
    >>> node_positions(inst)
    {'a': (0.0, 0.5), 'b': (1.0, 0.5), 'c': (1.0, 0.0)}
    """
    if instance.coords is not None:
        pos = np.asarray(instance.coords, dtype=float).copy()
        pos[:, 1] = -pos[:, 1]  # north up
    else:
        mds = _mds(np.asarray(instance.cost, dtype=float))
        pos = mds if mds is not None else _circle(instance.n_nodes)
    lo = pos.min(axis=0)
    span = float((pos.max(axis=0) - lo).max())
    if span <= 0:
        pos = _circle(instance.n_nodes) if instance.n_nodes > 1 else np.zeros((1, 2))
        lo = pos.min(axis=0)
        span = float((pos.max(axis=0) - lo).max()) or 1.0
    unit = (pos - lo) / span
    return {
        name: (round(float(x), 6), round(float(y), 6))
        for name, (x, y) in zip(instance.nodes, unit, strict=True)
    }


def _colour(p: float) -> str:
    """Light yellow-green (p = 0) to dark blue-green (p = 1)."""
    lo, hi = (237, 248, 177), (8, 81, 106)
    t = min(1.0, max(0.0, p)) ** 0.6
    r, g, b = (round(a + (c - a) * t) for a, c in zip(lo, hi, strict=True))
    return f"#{r:02x}{g:02x}{b:02x}"


def _fmt(v: float) -> str:
    return f"{v:.1f}"


def render_map(
    instance: Instance,
    probs: Mapping[str, float],
    *,
    proofs: Mapping[str, str] | None = None,
    title: str = "",
    style: MapStyle | None = None,
) -> str:
    """The SVG markup of the map with each node sized and coloured by ``probs``.

    Parameters
    ----------
    instance
        The environment (positions and edges come from it).
    probs
        Probability per node name (missing nodes count 0).
    proofs
        Optional proof state per node name (``unverified``, ``verified`` or ``rejected``): a
        marker dot in the paper's colours.
    title
        Accessible title of the drawing.
    style
        Sizes; defaults to :class:`MapStyle`.

    Returns
    -------
    str
        A self-contained ``<svg>`` element (all text escaped).
    """
    st = style or MapStyle()
    pos = node_positions(instance)
    w, h, m = st.width, st.height, st.margin
    ex = max((x for x, _ in pos.values()), default=0.0)
    ey = max((y for _, y in pos.values()), default=0.0)
    scale = min((w - 2 * m) / ex if ex > 0 else math.inf, (h - 2 * m) / ey if ey > 0 else math.inf)
    scale = scale if math.isfinite(scale) else 0.0
    ox, oy = (w - scale * ex) / 2, (h - scale * ey) / 2

    def xy(name: str) -> tuple[float, float]:
        x, y = pos[name]
        return ox + scale * x, oy + scale * y

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" class="kb-map" viewBox="0 0 {_fmt(w)} '
        f'{_fmt(h)}" role="img" aria-label="{escape(title or instance.name)}">',
        f"<title>{escape(title or instance.name)}</title>",
    ]
    if instance.cost_kind == "edges":
        out.append('<g class="edges">')
        for a, b, c in instance.edge_list():
            (x1, y1), (x2, y2) = xy(a), xy(b)
            out.append(
                f'<line x1="{_fmt(x1)}" y1="{_fmt(y1)}" x2="{_fmt(x2)}" y2="{_fmt(y2)}">'
                f"<title>{escape(a)} – {escape(b)}: {c:g}</title></line>"
            )
        out.append("</g>")
    out.append('<g class="nodes">')
    start = instance.nodes[instance.start]
    for name in instance.nodes:
        p = float(probs.get(name, 0.0))
        x, y = xy(name)
        r = st.r_min + (st.r_max - st.r_min) * math.sqrt(min(1.0, max(0.0, p)))
        label = f"{name}: p = {p:.3f}" + (" (start)" if name == start else "")
        out.append(
            f'<g class="node" data-node="{escape(name)}" data-p="{p:.6f}">'
            f"<title>{escape(label)}</title>"
        )
        if name == start:
            out.append(
                f'<circle class="start" cx="{_fmt(x)}" cy="{_fmt(y)}" r="{_fmt(r + 5)}"/>'
            )
        out.append(
            f'<circle cx="{_fmt(x)}" cy="{_fmt(y)}" r="{_fmt(r)}" fill="{_colour(p)}"/>'
        )
        state = (proofs or {}).get(name)
        if state is not None:
            colour = PROOF_COLOURS.get(state, PROOF_COLOURS["rejected"])
            out.append(
                f'<circle class="proof proof-{escape(state)}" cx="{_fmt(x + r * 0.75)}" '
                f'cy="{_fmt(y - r * 0.75)}" r="5" fill="{colour}"/>'
            )
        below = r + (5 if name == start else 0) + 13
        out.append(
            f'<text x="{_fmt(x)}" y="{_fmt(y + below)}" text-anchor="middle">{escape(name)}'
            f"</text>"
        )
        out.append(
            f'<text class="p" x="{_fmt(x)}" y="{_fmt(y + 4)}" text-anchor="middle">'
            f"{p:.2f}</text>"
            if r >= 12
            else ""
        )
        out.append("</g>")
    out.append("</g></svg>")
    return "".join(out)
