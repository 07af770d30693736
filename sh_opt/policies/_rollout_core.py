"""The arrays of ``table-rollout``'s compiled belief core, built once per instance.

:class:`HuntArrays` is the instance in a *local* numbering (the support nodes in node order,
then the start if it is not one of them) as the kernels of
:mod:`sh_opt.policies._rollout_kernels` read it, together with the exact sub-hunt tables of
:mod:`sh_opt.exact.tablebase` (built by :func:`build_arrays`; ``k`` is the largest subset
size that fits the entry budget, and at most ``n_objects - 2``: the tables never solve the
whole hunt, see ``formulations/anytime.md``, section 7).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import PolicyError
from ..instance import Instance

__all__ = ["HuntArrays", "Scratch", "build_arrays", "new_scratch", "local_state",
           "MAX_STATE_BITS", "BASE_NAMES"]

#: The cheap rules a base policy plays while the tables do not hold the unfound objects:
#: ``prob-prox`` (least travel cost over ``p_any``, the paper's rule), ``proximity`` (nearest
#: candidate), ``ratio-path`` (least travel cost over the expected number of objects seen),
#: ``table-greedy`` (one step on the best sub-hunt table bound), ``sub-hunt`` (the optimal move
#: of the hardest tabled sub-hunt); see :mod:`sh_opt.policies._rollout_kernels`.
BASE_NAMES = ("prob-prox", "proximity", "ratio-path", "table-greedy", "sub-hunt")

#: The memo key ``(found * n + cur) << n | visited``, times the number of bases, must fit in
#: a signed 64-bit integer.
MAX_STATE_BITS = 62


class HuntArrays(NamedTuple):
    """The instance as the kernels read it (local numbering; numba compiles NamedTuples).

    Scalars: ``n_obj``, ``n_nodes`` (local), ``full`` (mask of every object), ``max_out``
    (most outcomes of one look). Arrays: ``cost`` (local closure costs), ``pl_obj``,
    ``pl_prob``, ``pl_mask`` (object, prior, local node mask of each placement),
    ``obj_support`` (local node mask of each object's support), ``obj_support_of_node``
    (mask of the objects that may be seen at each local node), ``node_ptr``/``node_pl`` (the
    placements containing each local node, CSR, placement order), ``obj_first``,
    ``obj_count``; the subset tables' fields ``sub_*`` (:meth:`SubsetTables.fields
    <sh_opt.exact.tablebase.SubsetTables.fields>`).
    """

    n_obj: int
    n_nodes: int
    full: int
    max_out: int
    cost: np.ndarray
    pl_obj: np.ndarray
    pl_prob: np.ndarray
    pl_mask: np.ndarray
    obj_support: np.ndarray
    obj_support_of_node: np.ndarray
    node_ptr: np.ndarray
    node_pl: np.ndarray
    obj_first: np.ndarray
    obj_count: np.ndarray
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


class Scratch(NamedTuple):
    """Work arrays of the base-value loop: one row per stack frame (``f_*``: the state, its
    move, memo key, next outcome and running total; ``out_p``/``out_m``: its outcomes) and
    flat buffers used while a frame is opened (``post``, ``nlive``, ``mass``, ``pany``,
    ``nexp``, ``hit``, ``nhit``; ``hard_i``/``hard_v`` for ``table-greedy``), and the
    successor bounds of one state (:func:`~sh_opt.policies._rollout_kernels.successor_bounds`:
    ``dig`` the objects' table digits, ``code`` each sub-hunt's table address, ``g_p``/``g_m``/
    ``g_n`` every node's outcomes, ``g_lb`` their bounds, ``g_ncg``/``g_cgo``/``g_cgd`` the
    objects whose digit a look changes and by how much, ``pend_a``/``pend_i``/``pend_m`` the
    outcomes still to bound over every sub-hunt, sorted by mask, ``pend_lb`` their bounds,
    ``pend_nc``/``pend_o``/``pend_d`` their changed objects that are not found in them and
    the address change, ``run_lo`` where each run of one mask starts)."""

    f_cur: np.ndarray
    f_vis: np.ndarray
    f_found: np.ndarray
    f_act: np.ndarray
    f_key: np.ndarray
    f_i: np.ndarray
    f_nout: np.ndarray
    f_tot: np.ndarray
    out_p: np.ndarray
    out_m: np.ndarray
    post: np.ndarray
    nlive: np.ndarray
    mass: np.ndarray
    pany: np.ndarray
    nexp: np.ndarray
    hit: np.ndarray
    nhit: np.ndarray
    hard_i: np.ndarray
    hard_v: np.ndarray
    dig: np.ndarray
    code: np.ndarray
    g_p: np.ndarray
    g_m: np.ndarray
    g_n: np.ndarray
    g_lb: np.ndarray
    g_ncg: np.ndarray
    g_cgo: np.ndarray
    g_cgd: np.ndarray
    pend_a: np.ndarray
    pend_i: np.ndarray
    pend_m: np.ndarray
    pend_lb: np.ndarray
    pend_nc: np.ndarray
    pend_o: np.ndarray
    pend_d: np.ndarray
    run_lo: np.ndarray


def new_scratch(d: HuntArrays, n_hard: int) -> Scratch:
    """Scratch arrays sized for ``d``; ``table-greedy`` ranks ``n_hard`` sub-hunts."""
    rows, k, n, mo = d.n_nodes + 2, d.n_obj, d.n_nodes, d.max_out

    def ints(*shape):
        return np.zeros(shape, dtype=np.int64)

    return Scratch(ints(rows), ints(rows), ints(rows), ints(rows), ints(rows), ints(rows),
                   ints(rows), np.zeros(rows), np.zeros((rows, d.max_out)),
                   ints(rows, d.max_out), np.zeros(len(d.pl_obj)), ints(k), np.zeros(k),
                   np.zeros(n), np.zeros(n), np.zeros(k), ints(k), ints(max(1, n_hard)),
                   np.zeros(max(1, n_hard)), ints(k), ints(max(1, len(d.sub_masks))),
                   np.zeros((n, mo)), ints(n, mo), ints(n), np.zeros((n, mo)), ints(n),
                   ints(n, k), ints(n, k), ints(n * mo), ints(n * mo), ints(n * mo),
                   np.zeros(n * mo), ints(n * mo), ints(n * mo, k), ints(n * mo, k),
                   ints(n * mo + 1))


def _local_nodes(instance: Instance) -> np.ndarray:
    support = sorted(instance.support)
    extra = [] if instance.start in instance.support else [instance.start]
    return np.array(support + extra, dtype=np.int64)


def build_arrays(instance: Instance, max_entries: int,
                 max_k: int | None = None) -> tuple[HuntArrays, np.ndarray]:
    """The kernels' arrays of ``instance`` and the local numbering (global node of each).

    Parameters
    ----------
    instance
        The instance.
    max_entries
        Budget of the subset tables in float64 entries (0: no tables).
    max_k
        Largest tabled subset size (``None``: as large as the budget allows); capped at
        ``n_objects - 2`` in any case.

    Raises
    ------
    PolicyError
        If the state does not fit the 62-bit memo key.
    """
    nodes = _local_nodes(instance)
    local = {int(g): i for i, g in enumerate(nodes)}
    n, k = len(nodes), instance.n_objects
    tags = len(BASE_NAMES) + 2  # the kernels' N_TAGS: one per rule, V1, V2
    bits = n + math.ceil(math.log2(max(2, (1 << k) * n))) + math.ceil(math.log2(tags))
    if bits > MAX_STATE_BITS:
        raise PolicyError(
            f"instance {instance.name!r} is too large for 'table-rollout': {n} support nodes "
            f"and {k} objects need {bits} bits of state (at most {MAX_STATE_BITS})")
    t = instance.tables
    pl_nodes = [tuple(local[g] for g in p.nodes) for o in instance.objects for p in o.placements]
    pl_mask = np.array([sum(1 << i for i in ns) for ns in pl_nodes], dtype=np.int64)
    obj_support = np.zeros(k, dtype=np.int64)
    for j, o in enumerate(t.obj):
        obj_support[o] |= pl_mask[j]
    per_node = [[j for j, ns in enumerate(pl_nodes) if i in ns] for i in range(n)]
    seen_at = max(len({int(t.obj[j]) for j in js}) for js in per_node)
    cost = np.ascontiguousarray(instance.cost[np.ix_(nodes, nodes)], dtype=np.float64)
    obj_first = t.first.astype(np.int64)
    obj_count = np.array([len(o.placements) for o in instance.objects], dtype=np.int64)
    d = HuntArrays(
        k, n, (1 << k) - 1, 1 << seen_at, cost, t.obj.astype(np.int64),
        t.prob.astype(np.float64), pl_mask, obj_support,
        np.array([sum(1 << int(t.obj[j]) for j in js) for js in per_node], dtype=np.int64),
        np.cumsum([0] + [len(js) for js in per_node]).astype(np.int64),
        np.array([j for js in per_node for j in js], dtype=np.int64),
        obj_first, obj_count, *_tables(instance, pl_nodes, cost, obj_first, obj_count, pl_mask,
                                       t.obj.astype(np.int64), t.prob.astype(np.float64),
                                       max_entries, max_k))
    return d, nodes


class _TableInput(NamedTuple):
    """What :func:`sh_opt.exact.tablebase.build_tables` reads of a problem."""

    n_obj: int
    n_nodes: int
    cost: np.ndarray
    pl_obj: np.ndarray
    pl_prob: np.ndarray
    pl_mask: np.ndarray
    obj_first: np.ndarray
    obj_count: np.ndarray


def _tables(instance, pl_nodes, cost, obj_first, obj_count, pl_mask, pl_obj, pl_prob,
            max_entries, max_k) -> tuple:
    from ..exact.tablebase import SubsetTables, build_tables

    k = instance.n_objects
    cap = k - 2 if max_k is None else min(max_k, k - 2)
    if cap < 2 or max_entries < 1:
        return _sub_fields(SubsetTables.empty(k))
    obj_nodes = [sorted({i for p in pl_nodes[int(obj_first[o]):int(obj_first[o] + obj_count[o])]
                         for i in p}) for o in range(k)]
    data = _TableInput(k, len(cost), cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count)
    # The kernels read the dense layout (V_A(c, D) for every node), never the compact one.
    tables = build_tables(data, obj_nodes, max_entries, cap, layout="dense")
    return _sub_fields(tables)


def _sub_fields(tables) -> tuple:
    """The ``sub_*`` fields of :class:`HuntArrays`, in its order, from a (dense) table set.

    Only the fields the kernels read: the compact layout's fields are left out (numba passes a
    NamedTuple by value, so every array field costs reference counting on each call)."""
    fields = tables.fields()
    return tuple(fields[name] for name in HuntArrays._fields if name.startswith("sub_"))


def local_state(belief, local: dict[int, int]) -> tuple[int, int]:
    """``(visited, cur)`` of a belief in the local numbering (``cur`` -1 if off the support)."""
    v = 0
    vis = belief.visited
    for g, i in local.items():
        if vis >> g & 1:
            v |= 1 << i
    return v, local.get(belief.node, -1)
