"""Tour helpers for the TPP solver: local search for incumbents and cycle extraction.

These give upper bounds only; optimality always comes from the MILP in :mod:`._milp`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["improve_route", "route_length", "cycle_from_edges"]


def route_length(route: list[int], d: np.ndarray, closed: bool) -> float:
    """Length of ``route`` under the matrix ``d`` (closing leg included if ``closed``)."""
    total = float(sum(d[a, b] for a, b in zip(route[:-1], route[1:], strict=True)))
    if closed and len(route) > 1:
        total += float(d[route[-1], route[0]])
    return total


def _nearest_neighbour(nodes: list[int], d: np.ndarray) -> list[int]:
    route, rest = [nodes[0]], set(nodes[1:])
    while rest:
        last = route[-1]
        nxt = min(rest, key=lambda j: (d[last, j], j))
        route.append(nxt)
        rest.remove(nxt)
    return route


def improve_route(nodes: list[int], d: np.ndarray, closed: bool) -> list[int]:
    """A good route through ``nodes`` from ``nodes[0]`` (2-opt and or-opt, local optimum).

    Parameters
    ----------
    nodes : list of int
        The nodes to visit; ``nodes[0]`` is the fixed first node (depot or start).
    d : numpy.ndarray
        Symmetric distance matrix.
    closed : bool
        Closed tour (return to ``nodes[0]``) or open path (free end).
    """
    route = _nearest_neighbour(list(dict.fromkeys(nodes)), d)
    m = len(route)
    if m <= 2:
        return route
    improved = True
    while improved:
        improved = False
        # 2-opt: reverse route[i..j]
        for i in range(1, m - 1):
            for j in range(i + 1, m):
                a, b = route[i - 1], route[i]
                c = route[j]
                nxt = route[(j + 1) % m] if (closed or j + 1 < m) else None
                old = d[a, b] + (d[c, nxt] if nxt is not None else 0.0)
                new = d[a, c] + (d[b, nxt] if nxt is not None else 0.0)
                if new < old - 1e-9:
                    route[i : j + 1] = route[i : j + 1][::-1]
                    improved = True
        # or-opt: move one node elsewhere (length change computed from the legs touched)
        for i in range(1, m):
            node = route[i]
            trial = route[:i] + route[i + 1 :]
            prev, nxt = trial[i - 1], _after(trial, i - 1, closed)
            gain = d[prev, node] + (d[node, nxt] - d[prev, nxt] if nxt is not None else 0.0)
            for k in range(1, m):
                if k == i:
                    continue
                a, b = trial[k - 1], _after(trial, k - 1, closed)
                add = d[a, node] + (d[node, b] - d[a, b] if b is not None else 0.0)
                if add < gain - 1e-9:
                    route, improved = trial[:k] + [node] + trial[k:], True
                    break
    return route


def _after(route: list[int], pos: int, closed: bool) -> int | None:
    """The node after ``route[pos]`` (the first one on a closed tour; ``None`` at an open end)."""
    if pos + 1 < len(route):
        return route[pos + 1]
    return route[0] if closed else None


def cycle_from_edges(root: int, edges: dict[tuple[int, int], int]) -> list[int]:
    """The node sequence of the cycle through ``root`` given edge multiplicities (i < j keys).

    A doubled edge ``root - j`` (multiplicity 2) is the two-node tour ``[root, j]``.
    """
    adj: dict[int, list[int]] = {}
    for (i, j), mult in edges.items():
        for _ in range(mult):
            adj.setdefault(i, []).append(j)
            adj.setdefault(j, []).append(i)
    if root not in adj:
        return [root]
    route, prev, cur = [root], None, root
    while True:
        options = sorted(adj[cur])
        if prev is None:
            nxt = options[0]
        else:
            rest = list(options)
            rest.remove(prev)
            nxt = rest[0]
        if nxt == root:
            break
        route.append(nxt)
        prev, cur = cur, nxt
        if len(route) > len(adj) + 1:  # pragma: no cover - guarded by the caller
            raise RuntimeError("edge set is not a single cycle")
    return route
