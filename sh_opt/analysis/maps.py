"""The map figure: an instance drawn with its priors and, optionally, a hunt's route.

Node positions are the instance's coordinates where it has them; otherwise a classical
multidimensional scaling of the (symmetrised) metric closure, so that nodes close in travel
cost are drawn close (deterministic: an eigen-decomposition, no random layout). The map's own
edges are drawn when the map is incomplete (for a complete graph they would hide everything).
Node colour is the prior probability of seeing an object there: one object's, or that of
seeing at least one (``p_any``, the paper's ``p^n``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..belief import Belief
from ..instance import Instance
from .figures import _axes

__all__ = ["layout", "plot_map"]


def layout(instance: Instance) -> np.ndarray:
    """``(n_nodes, 2)`` drawing positions: the coordinates, or an MDS of the travel costs.

    >>> inst = Instance.from_matrix([[0, 3, 4], [3, 0, 5], [4, 5, 0]], {"m": {"1": 1.0}})
    >>> xy = layout(inst)
    >>> round(float(np.hypot(*(xy[0] - xy[1]))), 6), round(float(np.hypot(*(xy[1] - xy[2]))), 6)
    (3.0, 5.0)
    """
    if instance.coords is not None:
        return np.asarray(instance.coords, dtype=float)[:, :2]
    c = np.array(instance.cost, dtype=float)
    finite = np.isfinite(c)
    c[~finite] = c[finite].max() * 2 if finite.any() else 1.0
    d = (c + c.T) / 2
    n = len(d)
    j = np.eye(n) - 1.0 / n
    b = -0.5 * j @ (d**2) @ j
    w, v = np.linalg.eigh(b)
    order = np.argsort(w)[::-1][:2]
    xy = v[:, order] * np.sqrt(np.clip(w[order], 0, None))
    if xy.shape[1] < 2:
        xy = np.column_stack([xy, np.zeros(n)])
    for k in range(2):  # fix the sign so the drawing does not flip between runs
        if xy[np.argmax(np.abs(xy[:, k])), k] < 0:
            xy[:, k] = -xy[:, k]
    return xy


def _node_of(instance: Instance, node: int | str) -> int:
    if isinstance(node, str):
        if node not in instance.node_index:
            raise ValueError(f"route: unknown node {node!r}")
        return instance.node_index[node]
    if not 0 <= int(node) < instance.n_nodes:
        raise ValueError(f"route: node index {node!r} out of range 0..{instance.n_nodes - 1}")
    return int(node)


def plot_map(
    instance: Instance,
    ax=None,
    obj: int | str | None = None,
    route: Sequence[int | str] | object | None = None,
    labels: bool = True,
):
    """Draw the instance: nodes coloured by prior probability, the start, and a route.

    Parameters
    ----------
    instance
        The instance.
    obj
        An object (name or index) whose prior to show; ``None``: the probability of seeing
        at least one object at each node.
    route
        Nodes visited in order (indices or names, or a :class:`~sh_opt.HuntRecord`, whose
        ``path`` is used); drawn along the map's shortest paths, numbered.
    labels
        Write node names.

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _axes(ax, figsize=(6.4, 5.2))
    xy = layout(instance)
    belief = Belief.prior(instance)
    if obj is None:
        p, what = belief.p_any, "P(at least one object seen)"
    else:
        k = obj if isinstance(obj, int) else instance.object_index.get(obj)
        if k is None or not 0 <= k < instance.n_objects:
            known = ", ".join(o.name for o in instance.objects)
            raise ValueError(f"unknown object {obj!r}; the instance has: {known}")
        p, what = belief.node_prob[k], f"P({instance.objects[k].name} seen)"
    if not instance.is_metric_map:
        direct = np.asarray(instance.direct)
        for a, b in zip(*np.nonzero(np.isfinite(direct) & ~np.eye(len(direct), dtype=bool)),
                        strict=True):
            if a < b or not np.isfinite(direct[b, a]):
                ax.plot(*xy[[a, b]].T, color="0.8", linewidth=0.8, zorder=1)
    sc = ax.scatter(xy[:, 0], xy[:, 1], c=p, cmap="viridis", vmin=0.0, vmax=max(1e-12, p.max()),
                    s=60 + 340 * p / max(1e-12, p.max()), edgecolors="black", zorder=3)
    ax.figure.colorbar(sc, ax=ax, label=what)
    s = instance.start
    ax.scatter(*xy[s], marker="*", s=300, color="red", edgecolors="black", zorder=4,
               label=f"start ({instance.nodes[s]})")
    if route is not None:
        nodes = [_node_of(instance, n) for n in getattr(route, "path", route)]
        for i, (a, b) in enumerate(zip(nodes, nodes[1:], strict=False), start=1):
            legs = instance.route(a, b)
            pts = xy[legs]
            ax.plot(pts[:, 0], pts[:, 1], color="tab:red", linewidth=1.6, alpha=0.8, zorder=2,
                    label="route" if i == 1 else None)
            ax.annotate("", xy=pts[-1], xytext=pts[-2],
                        arrowprops={"arrowstyle": "->", "color": "tab:red"}, zorder=2)
            ax.annotate(str(i), xy=pts[-1], xytext=(6, -10), textcoords="offset points",
                        color="tab:red", fontsize="small")
    if labels:
        for i, name in enumerate(instance.nodes):
            ax.annotate(name, xy=xy[i], xytext=(5, 5), textcoords="offset points",
                        fontsize="x-small")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xticks([])
    ax.set_yticks([])
    title = f"{instance.name}: prior {what}"
    ax.set_title(title if route is None else f"{title} and a route")
    ax.legend(fontsize="small", loc="best")
    return ax
