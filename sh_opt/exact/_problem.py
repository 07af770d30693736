"""The instance in the solver's numbering, and the memo tables (see :mod:`sh_opt.exact.solve`).

:class:`Problem` holds the arrays the compiled kernel (:mod:`sh_opt.exact._kernel`) reads: the
solver's nodes are the support nodes (first, in node order), then the start and any
off-support node the robot stands on; placements as node bitmasks; the tables of the lower
bounds (:mod:`sh_opt.exact.bounds`); and per-depth scratch.
"""

from __future__ import annotations

import numpy as np

from ..errors import PolicyError
from ..instance import Instance

__all__ = ["Problem"]

_MAX_OUTCOME_BITS = 12
#: The perfect-information bound: its Held-Karp table over transversals has at most this many
#: floats (8 objects x 3 placements: 4**8 x 8), and it enumerates at most this many
#: arrangements per state.
_HELD_KARP_MAX_ENTRIES = 1 << 22
_OFFLINE_MAX_ARRANGEMENTS = 8192
#: Store the bounds of children that are not expanded (faster, about 3x the memo entries).
_STORE_CHILD_BOUNDS = 1


def _kernel():
    """The compiled kernel, imported on first use (numba stays out of ``import sh_opt``)."""
    from . import _kernel

    return _kernel


class Problem:
    """The instance in the solver's numbering: the support nodes and the start (and ``extra``).

    Parameters
    ----------
    instance : Instance
        The instance.
    extra : int or None
        A further node the robot may stand on (an off-support node reached by a deviation).
    """

    def __init__(self, instance: Instance, extra: int | None = None) -> None:
        self.instance = instance
        support = sorted(instance.support)
        others = [g for g in dict.fromkeys((instance.start, extra)) if g is not None]
        self.nodes = np.array(support + [g for g in others if g not in support], dtype=np.int64)
        self.n_support = len(support)
        self.local = {int(g): i for i, g in enumerate(self.nodes)}
        n, k = len(self.nodes), instance.n_objects
        if k + n + max(1, (n - 1).bit_length()) > 62:
            raise PolicyError(
                f"instance {instance.name!r} is too large for the exact solver: {n} nodes and "
                f"{k} objects need more than 62 bits of state"
            )
        pl_nodes = [
            tuple(self.local[g] for g in p.nodes) for o in instance.objects for p in o.placements
        ]
        t = instance.tables
        pl_mask = np.array([sum(1 << i for i in ns) for ns in pl_nodes], dtype=np.int64)
        obj_support = np.zeros(k, dtype=np.int64)
        for j, o in enumerate(t.obj):
            obj_support[o] |= pl_mask[j]
        per_node = [[j for j, ns in enumerate(pl_nodes) if i in ns] for i in range(n)]
        counts = [len({int(t.obj[j]) for j in js}) for js in per_node]
        seen_at = max(counts)
        if seen_at > _MAX_OUTCOME_BITS:
            where = instance.nodes[int(self.nodes[counts.index(seen_at)])]
            raise PolicyError(
                f"instance {instance.name!r}: {seen_at} objects may be seen at node {where!r}; "
                f"at most {_MAX_OUTCOME_BITS} are supported by the exact solver"
            )
        from .bounds import held_karp_paths, placement_tables, transversal_radix

        cost = np.ascontiguousarray(instance.cost[np.ix_(self.nodes, self.nodes)])
        pl_dist, pair_path = placement_tables(cost, pl_nodes)
        obj_single = np.array(
            [all(len(p.nodes) == 1 for p in o.placements) for o in instance.objects],
            dtype=np.int64,
        )
        obj_first = t.first.astype(np.int64)
        obj_count = np.array([len(o.placements) for o in instance.objects], dtype=np.int64)
        pl_node = np.array([ns[0] if len(ns) == 1 else -1 for ns in pl_nodes], dtype=np.int64)
        stride, size = transversal_radix(obj_count, obj_single, _HELD_KARP_MAX_ENTRIES)
        hk = held_karp_paths(cost, stride, size, obj_first, obj_count, pl_node)
        self.pb = (
            np.array([k, n, (1 << k) - 1, _OFFLINE_MAX_ARRANGEMENTS, _STORE_CHILD_BOUNDS],
                     dtype=np.int64),
            cost,
            t.obj.astype(np.int64),
            t.prob.astype(np.float64),
            pl_mask,
            obj_support,
            np.cumsum([0] + [len(js) for js in per_node]).astype(np.int64),
            np.array([j for js in per_node for j in js], dtype=np.int64),
            pl_dist,
            pair_path,
            obj_first,
            obj_count,
            hk,
            stride,
            pl_node,
        )
        depth, n_out, n_pl = n + 2, 1 << seen_at, len(pl_nodes)
        self.sc = (
            np.zeros((depth, n_pl)),
            np.zeros(depth, dtype=np.int64),
            np.zeros((depth, n), dtype=np.int64),
            np.zeros((depth, n)),
            np.zeros((depth, n)),
            np.zeros((depth, n), dtype=np.int64),
            np.zeros((depth, n, n_out)),
            np.zeros((depth, n, n_out), dtype=np.int64),
            np.zeros((depth, n, n_out)),
            np.zeros((depth, n, n_out), dtype=np.int8),
            np.zeros((depth, n), dtype=np.int64),
            np.zeros(k),
            np.zeros(k, dtype=np.int64),
            np.zeros(k, dtype=np.int64),
            np.zeros(k),
            np.zeros(n_pl),
            np.zeros(n_pl, dtype=np.int64),
            np.zeros(k),
            np.zeros((k, max(len(o.placements) for o in instance.objects)), dtype=np.int64),
            np.zeros(k, dtype=np.int64),
            np.zeros(k, dtype=np.int64),
            np.zeros(k, dtype=np.int64),
            np.zeros(4, dtype=np.int64),
            np.zeros(8, dtype=np.int64),
        )
        self.nbytes = sum(a.nbytes for a in self.pb + self.sc)

    def state(self, node: int, visited: int, found: int) -> tuple[int, int, int]:
        """A belief's ``(node, visited, found)`` in the solver's numbering."""
        v = 0
        for i, g in enumerate(self.nodes.tolist()):
            if visited >> g & 1:
                v |= 1 << i
        return self.local[node], v, found

    def key(self, cur: int, visited: int, found: int) -> int:
        """The canonical memo key (:func:`sh_opt.exact._kernel.canonical_key`)."""
        return int(_kernel().canonical_key(cur, visited, found, self.pb))


class _Table:
    """A memo table (hash arrays) with its counters."""

    def __init__(self, cap: int = 1 << 12) -> None:
        self.kernel = K = _kernel()
        self.arrays = (
            np.full(cap, -1, dtype=np.int64),
            np.zeros(cap),
            np.zeros(cap, dtype=np.int8),
            np.full(cap, -1, dtype=np.int64),
        )
        self.ctr = np.zeros(K.N_COUNTERS, dtype=np.int64)
        self._set_load()

    def _set_load(self) -> None:
        K = self.kernel
        self.ctr[K.C_MAX_LOAD] = int(len(self.arrays[0]) * 0.7)
        self.ctr[K.C_FULL] = 0

    def grow(self) -> None:
        self.arrays = self.kernel.grow(self.arrays, 2 * len(self.arrays[0]))
        self._set_load()

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.arrays)

    def actions(self) -> dict[int, int]:
        keys, _, _, acts = self.arrays
        sel = keys != -1
        return dict(zip(keys[sel].tolist(), acts[sel].tolist(), strict=True))
