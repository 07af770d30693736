"""The instance in the solver's numbering, and the memo tables (see :mod:`sh_opt.exact.solve`).

:class:`Problem` holds the arrays the compiled kernel (:mod:`sh_opt.exact._kernel`) reads: the
solver's nodes are the support nodes (first, in node order), then the start and any
off-support node the robot stands on; placements as node bitmasks; the tables of the lower
bounds (:mod:`sh_opt.exact.bounds`); and per-depth scratch.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..errors import PolicyError
from ..instance import Instance

__all__ = ["Problem", "SearchConfig", "ProblemData", "Scratch", "HashTable"]

_MAX_OUTCOME_BITS = 12
#: The perfect-information bound: its Held-Karp table over transversals has at most this many
#: floats (8 objects x 3 placements: 4**8 x 8), and it enumerates at most this many
#: arrangements per state.
_HELD_KARP_MAX_ENTRIES = 1 << 22
_OFFLINE_MAX_ARRANGEMENTS = 8192
#: Store the bounds of children that are not expanded (faster, about 3x the memo entries).
_STORE_CHILD_BOUNDS = 1


#: Smallest table size ``k`` at which :attr:`SearchConfig.lazy_bounds` and
#: :attr:`SearchConfig.state_bound_gap` apply (below it every state gets ``state_bound``, as
#: without tables): they were measured at k = 5 (8 x 3) and 6 (10 x 3); with pair tables on a
#: 6-object hunt they made a search 6x slower
#: (``tests/exact/test_compact_tables.py::test_the_table_fill_stops_at_its_time...``).
STATE_BOUND_GAP_MIN_K = 5


@dataclass(frozen=True)
class SearchConfig:
    """Settings of the exact search (the defaults are the measured best).

    Attributes
    ----------
    max_table_entries : int or None
        Budget (float64 entries) of the subset tables of :mod:`sh_opt.exact.tablebase`
        (``None``: :data:`~sh_opt.exact.tablebase.DEFAULT_MAX_ENTRIES`; 0: no tables).
    max_table_k : int or None
        Largest tabled subset size (``None``: as large as the budget allows).
    store_child_bounds : bool
        Store the bounds of children that are not expanded (faster, more memo entries).
    max_arrangements : int
        Most arrangements the perfect-information bound enumerates per state.
    table_layout : str
        ``"auto"`` (the compact layout of :class:`~sh_opt.exact.tablebase.CompactLayout`
        when the tabled objects' supports are pairwise disjoint, it fits larger subsets than
        the dense one, whose reads are faster, and the dense tables would leave at least
        4 objects to the search; else dense), ``"dense"`` or
        ``"compact"`` (an error if the supports overlap).
    lazy_bounds : bool
        With subset tables of at least ``STATE_BOUND_GAP_MIN_K`` (5) objects, a child state
        that is only bounded (not expanded) gets the table bound alone; ``state_bound`` is
        added when the search expands it (``formulations/optimal.md``, "Lazy child bounds").
        With smaller tables the table bound alone is too weak (measured: a 6-object hunt with
        pair tables searched 6x longer), so every child gets both, as before.
    state_bound_gap : int or None
        With ``k``-subset tables, the search adds the closed-form ``state_bound`` to the
        table bound only at states with more than ``k + state_bound_gap`` unfound objects
        (``None``: at every state). Measured on 10 x 3 (``k = 6``): it exceeded the table
        bound at 1-7% of the states the search proved, and leaving it out halved the
        search's CPU time at the same number of expansions. Applied only with tables of at
        least ``STATE_BOUND_GAP_MIN_K`` (5) objects, where it was measured (8 x 3: k = 5,
        10 x 3: k = 6): with small tables the table bound is weak at the states it would
        leave to it (a 6-object hunt with pair tables searched 6x longer).
    """

    max_table_entries: int | None = None
    max_table_k: int | None = None
    store_child_bounds: bool = bool(_STORE_CHILD_BOUNDS)
    max_arrangements: int = _OFFLINE_MAX_ARRANGEMENTS
    table_layout: str = "auto"
    lazy_bounds: bool = True
    state_bound_gap: int | None = 4

    def __post_init__(self) -> None:
        for name in ("max_table_entries", "max_table_k", "state_bound_gap"):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
                raise ValueError(f"SearchConfig.{name} = {v!r} not understood; "
                                 "expected an integer >= 0 or None")
        if not isinstance(self.max_arrangements, int) or self.max_arrangements < 1:
            raise ValueError(f"SearchConfig.max_arrangements = {self.max_arrangements!r} not "
                             "understood; expected an integer >= 1")
        if self.table_layout not in ("auto", "dense", "compact"):
            raise ValueError(f"SearchConfig.table_layout = {self.table_layout!r} not "
                             "understood; expected 'auto', 'dense' or 'compact'")


class ProblemData(NamedTuple):
    """The instance as the compiled kernel reads it (numba compiles NamedTuples).

    Scalars: ``n_obj``, ``n_nodes``, ``full`` (the mask of every object),
    ``max_arrangements`` (cap of the perfect-information bound's enumeration),
    ``store_child_bounds`` (1: store the bounds of children not expanded), ``lazy_bounds``
    (1: the search's child bounds are the table bound alone until expanded; set with the
    tables), ``state_bound_above`` (the search adds ``state_bound`` only at states with more
    unfound objects; -1: at all; set with the tables). Arrays: ``cost``
    (solver nodes), ``pl_obj``, ``pl_prob``, ``pl_mask`` (object, prior, node mask of each
    placement), ``obj_support`` (node mask of each object), ``node_ptr``/``node_pl`` (the
    placements containing each node, CSR), ``pl_dist``, ``pair_path``
    (:func:`~sh_opt.exact.bounds.placement_tables`), ``obj_first``, ``obj_count`` (each
    object's placements), ``hk`` (Held-Karp table), ``stride`` (its mixed radix), ``pl_node``
    (node of a single-node placement, else -1), and the subset tables of
    :mod:`sh_opt.exact.tablebase` (``sub_*``).
    """

    n_obj: int
    n_nodes: int
    full: int
    max_arrangements: int
    store_child_bounds: int
    lazy_bounds: int
    state_bound_above: int
    cost: np.ndarray
    pl_obj: np.ndarray
    pl_prob: np.ndarray
    pl_mask: np.ndarray
    obj_support: np.ndarray
    node_ptr: np.ndarray
    node_pl: np.ndarray
    pl_dist: np.ndarray
    pair_path: np.ndarray
    obj_first: np.ndarray
    obj_count: np.ndarray
    hk: np.ndarray
    stride: np.ndarray
    pl_node: np.ndarray
    sub_k: int
    sub_masks: np.ndarray
    sub_offset: np.ndarray
    sub_stride: np.ndarray
    sub_lookup: np.ndarray
    sub_values: np.ndarray
    sub_obj_nodes: np.ndarray
    sub_obj_ns: np.ndarray
    sub_pat2dig: np.ndarray
    sub_radix: np.ndarray
    sub_members: np.ndarray
    sub_compact: int
    sub_unobs: np.ndarray
    sub_nunobs: np.ndarray
    sub_cum: np.ndarray
    sub_ctot: np.ndarray


class Scratch(NamedTuple):
    """Per-depth and flat work arrays of the kernel (depth = recursion level).

    Per depth ``d``: ``post`` (posterior), ``n_act`` (number of moves), ``a_node``,
    ``a_cost``, ``a_q`` (move target, cost, Q bound), ``a_nout`` (its outcomes), ``o_p``,
    ``o_f``, ``o_lb``, ``o_ex`` (each outcome's probability, found mask, bound, exactness),
    ``order`` (moves by Q). Flat: ``hit``, ``nhit``, ``nlive`` (per object, move building),
    ``mass``, ``hpost`` (posteriors), ``sort_buf``, ``cdf`` (distance bound), ``lst``,
    ``cnt``, ``idx``, ``pos`` (perfect-information bound), ``order1``, ``best_order``
    (one-object case).
    """

    post: np.ndarray
    n_act: np.ndarray
    a_node: np.ndarray
    a_cost: np.ndarray
    a_q: np.ndarray
    a_nout: np.ndarray
    o_p: np.ndarray
    o_f: np.ndarray
    o_lb: np.ndarray
    o_ex: np.ndarray
    order: np.ndarray
    hit: np.ndarray
    nhit: np.ndarray
    nlive: np.ndarray
    mass: np.ndarray
    hpost: np.ndarray
    sort_buf: np.ndarray
    cdf: np.ndarray
    lst: np.ndarray
    cnt: np.ndarray
    idx: np.ndarray
    pos: np.ndarray
    order1: np.ndarray
    best_order: np.ndarray


class HashTable(NamedTuple):
    """An open-addressing memo table: ``keys`` (-1 = empty), ``vals``, ``flags`` (1 = exact
    value, 0 = lower bound), ``acts`` (the optimal move of an exact entry, else -1)."""

    keys: np.ndarray
    vals: np.ndarray
    flags: np.ndarray
    acts: np.ndarray


def _no_tables(n_obj: int) -> tuple:
    """The ``sub_*`` fields of a problem without subset tables."""
    from .tablebase import SubsetTables

    return tuple(SubsetTables.empty(n_obj).fields().values())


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
    config : SearchConfig or None
        Settings (default: ``SearchConfig()``).
    """

    def __init__(self, instance: Instance, extra: int | None = None, *,
                 config: SearchConfig | None = None) -> None:
        self.config = config = SearchConfig() if config is None else config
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
        self.pb = ProblemData(
            k, n, (1 << k) - 1, config.max_arrangements, int(config.store_child_bounds), 0, -1,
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
            *_no_tables(k),
        )
        from .tablebase import SubsetTables

        self.tables = SubsetTables.empty(k)
        self._obj_nodes = [
            sorted({i for p in pl_nodes[int(t.first[o]):int(t.first[o])
                                        + len(instance.objects[o].placements)] for i in p})
            for o in range(k)
        ]
        self._tables_built = False
        depth, n_out, n_pl = n + 2, 1 << seen_at, len(pl_nodes)
        self.sc = Scratch(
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
        self._data_nbytes = sum(a.nbytes for a in self.pb + self.sc if isinstance(a, np.ndarray))

    @property
    def nbytes(self) -> int:
        """Size of the problem's arrays (data, scratch, subset tables)."""
        return self._data_nbytes + self.tables.nbytes

    def ensure_tables(self, max_seconds: float | None = None) -> None:
        """Build the subset tables (:mod:`sh_opt.exact.tablebase`) once, before a search.

        The table size ``k`` is the largest that fits the config's budget and whose estimated
        construction time is at most ``max_seconds`` (``None``: no time limit).
        """
        if self._tables_built:
            return
        from .tablebase import DEFAULT_MAX_ENTRIES, build_tables

        cfg = self.config
        budget = DEFAULT_MAX_ENTRIES if cfg.max_table_entries is None else cfg.max_table_entries
        self.tables = build_tables(self.pb, self._obj_nodes, budget, cfg.max_table_k,
                                   max_seconds=max_seconds, layout=cfg.table_layout)
        k = self.tables.k
        self.pb = self.pb._replace(
            **self.tables.fields(),
            lazy_bounds=int(cfg.lazy_bounds and cfg.store_child_bounds
                            and k >= STATE_BOUND_GAP_MIN_K),
            state_bound_above=-1 if k < STATE_BOUND_GAP_MIN_K or cfg.state_bound_gap is None
            else k + cfg.state_bound_gap)
        self._tables_built = True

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
        self.arrays = HashTable(
            np.full(cap, -1, dtype=np.int64),
            np.zeros(cap),
            np.zeros(cap, dtype=np.int8),
            np.full(cap, -1, dtype=np.int64),
        )
        self.ctr = np.zeros(K.N_COUNTERS, dtype=np.int64)
        self._set_load()

    def _set_load(self) -> None:
        K = self.kernel
        self.ctr[K.C_MAX_LOAD] = int(len(self.arrays.keys) * 0.7)
        self.ctr[K.C_FULL] = 0

    def grow(self) -> None:
        self.arrays = HashTable(*self.kernel.grow(self.arrays, 2 * len(self.arrays.keys)))
        self._set_load()

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in self.arrays)

    def actions(self) -> dict[int, int]:
        keys, _, _, acts = self.arrays
        sel = keys != -1
        return dict(zip(keys[sel].tolist(), acts[sel].tolist(), strict=True))
