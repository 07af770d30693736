"""Compiled core of the Bayes-optimal solver: memo table, budgeted search, policy evaluation.

States are ``(cur, V, F)``: the robot's node, the bitmask of visited nodes and the bitmask of
found objects, in the solver's node numbering (support nodes and the start). The memo key is
the *canonical* state ``(cur, F, V & U(F))`` where ``U(F)`` is the union of the supports of the
unfound objects: visited nodes outside it no longer change any posterior.

The search is a depth-first branch-and-bound over the AND-OR tree (decisions, then observation
outcomes) with a budget ``beta``: :func:`search` returns ``(value, True)`` with the exact optimal
expected remaining cost if it is below ``beta``, else ``(lb, False)`` with a certified lower
bound ``lb`` (``lb >= beta`` unless the search was stopped by its expansion budget). Memo
entries are either exact values with their optimal action or lower bounds. See
``formulations/optimal.md``.

Data are passed as NamedTuples of arrays (numba compiles them), defined in
:mod:`sh_opt.exact._problem`: ``pb`` (:class:`~sh_opt.exact._problem.ProblemData`, the
instance), ``tb`` (:class:`~sh_opt.exact._problem.HashTable`, a memo table), ``sc``
(:class:`~sh_opt.exact._problem.Scratch`, one slice per recursion depth and flat buffers), and
``ctr`` (an ``int64`` array of counters, the ``C_*`` constants).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..belief import mask_posterior as _mask_posterior_py
from .bounds import single_object_value, state_bound
from .tablebase import table_bound

mask_posterior = njit(cache=True)(_mask_posterior_py)

C_ENTRIES, C_EXPANDED, C_MAX_EXPAND, C_ABORT, C_FULL, C_MAX_LOAD, C_STOP = range(7)
#: ``C_STOP`` is set (to 1) from another thread at a deadline (:class:`sh_opt.exact._deadline.
#: Deadline`): the entry points run without the GIL (``nogil``), read it at every expansion or
#: evaluated state and stop; it is never cleared by the kernel.
N_COUNTERS = 7
_EMPTY = -1
_HASH = np.uint64(0x9E3779B97F4A7C15)
#: ``False`` as a global, not a literal: a literal argument in a recursive call makes numba
#: compile a second specialisation, and cached mutual recursion crashes on loading.
_NO = np.bool_(False)


@njit(cache=True)
def canonical_key(cur, visited, found, pb):  # pragma: no cover
    """The memo key of a state (see the module docstring)."""
    obj_support = pb.obj_support
    n_obj, n_nodes = pb.n_obj, pb.n_nodes
    union = np.int64(0)
    for k in range(n_obj):
        if not (found >> k) & 1:
            union |= obj_support[k]
    return ((found * n_nodes + cur) << n_nodes) | (visited & union)


@njit(cache=True)
def _slot(keys, key):  # pragma: no cover
    mask = np.int64(len(keys) - 1)
    x = np.uint64(key)
    x ^= x >> np.uint64(31)
    x *= _HASH
    x ^= x >> np.uint64(29)
    i = np.int64(x & np.uint64(mask))
    while keys[i] != key and keys[i] != _EMPTY:
        i = (i + 1) & mask
    return i


@njit(cache=True)
def _store(tb, ctr, key, value, exact, act):  # pragma: no cover
    keys, vals, flags, acts = tb.keys, tb.vals, tb.flags, tb.acts
    i = _slot(keys, key)
    if keys[i] == _EMPTY:
        if ctr[C_ENTRIES] >= ctr[C_MAX_LOAD]:
            ctr[C_FULL] = 1
            return
        keys[i] = key
        ctr[C_ENTRIES] += 1
    elif flags[i] == 1:
        return
    elif exact != 1:  # a lower bound: keep the larger; complete (0) if either one is
        if vals[i] < value:
            vals[i] = value
        if exact == 0:
            flags[i] = 0
        return
    vals[i] = value
    flags[i] = exact
    acts[i] = act


@njit(cache=True)
def grow(tb, new_cap):  # pragma: no cover
    """A copy of a hash table with capacity ``new_cap`` (a power of two)."""
    keys, vals, flags, acts = tb.keys, tb.vals, tb.flags, tb.acts
    nk = np.full(new_cap, _EMPTY, dtype=np.int64)
    nv = np.zeros(new_cap)
    nf = np.zeros(new_cap, dtype=np.int8)
    na = np.full(new_cap, -1, dtype=np.int64)
    for i in range(len(keys)):
        if keys[i] != _EMPTY:
            j = _slot(nk, keys[i])
            nk[j] = keys[i]
            nv[j] = vals[i]
            nf[j] = flags[i]
            na[j] = acts[i]
    return nk, nv, nf, na


@njit(cache=True)
def _child_bound(m, visited, found, pb, tb, sc, ctr, lazy):  # pragma: no cover
    """Lower bound (and exactness) of the state after observing ``m`` with ``found``.

    With ``lazy`` (the search, with subset tables and stored child bounds), the bound is the
    table bound alone, stored as *pending* (flag 2): :func:`search` adds ``state_bound`` if it
    ever expands the state (most children are only bounded, never expanded)."""
    if found == pb.full:
        return 0.0, True
    keys, vals, flags = tb.keys, tb.vals, tb.flags
    key = canonical_key(m, visited, found, pb)
    i = _slot(keys, key)
    if keys[i] == key:
        return vals[i], flags[i] == 1
    hpost = sc.hpost
    mask_posterior(pb.pl_obj, pb.pl_prob, pb.pl_mask, visited, found, sc.mass, hpost)
    exact, first = single_object_value(m, hpost, found, pb, sc.order1, sc.best_order)
    if exact >= 0.0:
        _store(tb, ctr, key, exact, 1, first)
        return exact, True
    tv, t_exact = table_bound(m, visited, found, pb)
    if t_exact:  # the unfound objects are one tabled sub-hunt: its optimum (move: least Q)
        _store(tb, ctr, key, tv, 1, -1)
        return tv, True
    if lazy and pb.store_child_bounds:
        _store(tb, ctr, key, tv, 2, -1)
        return tv, False
    h = max(state_bound(m, hpost, found, pb, sc), tv)
    if pb.store_child_bounds:  # keep the bound: it is looked up again from other parents
        _store(tb, ctr, key, h, 0, -1)
    return h, False


@njit(cache=True)
def _outcomes(d, a, cur, m, found, pb, sc):  # pragma: no cover
    """Fill slot ``a`` of depth ``d`` with the move to ``m`` and its outcomes (probabilities
    ``o_p``, found masks ``o_f``; posterior ``sc.post[d]`` and ``sc.nlive`` prepared by
    :func:`prepare_state`); return their number."""
    pl_obj, node_ptr, node_pl = pb.pl_obj, pb.node_ptr, pb.node_pl
    post = sc.post[d]
    o_p, o_f = sc.o_p[d, a], sc.o_f[d, a]
    hit, nhit, nlive = sc.hit, sc.nhit, sc.nlive
    n_obj = pb.n_obj
    hit[:] = 0.0
    nhit[:] = 0
    for r in range(node_ptr[m], node_ptr[m + 1]):
        j = node_pl[r]
        if post[j] > 0.0:
            hit[pl_obj[j]] += post[j]
            nhit[pl_obj[j]] += 1
    o_p[0] = 1.0
    o_f[0] = found
    n = 1
    for k in range(n_obj):
        if nhit[k] == 0:
            continue
        bit = np.int64(1) << k
        # certainly seen: every live placement of k contains m (or, as in
        # sh_opt.belief.outcome_distribution, rounding leaves no mass elsewhere)
        if nhit[k] == nlive[k] or hit[k] >= 1.0:
            for i in range(n):
                o_f[i] |= bit
        else:
            q = hit[k]
            for i in range(n):
                o_p[n + i] = o_p[i] * q
                o_f[n + i] = o_f[i] | bit
                o_p[i] = o_p[i] * (1.0 - q)
            n *= 2
    sc.a_node[d][a] = m
    sc.a_cost[d][a] = pb.cost[cur, m]
    sc.a_nout[d][a] = n
    return n


@njit(cache=True)
def _build_action(d, a, cur, m, visited, found, pb, tb, sc, ctr, lazy):  # pragma: no cover
    """Fill slot ``a`` of depth ``d`` with the move to ``m``: outcomes, child bounds, Q bound."""
    n = _outcomes(d, a, cur, m, found, pb, sc)
    o_p, o_f, o_lb, o_ex = sc.o_p[d, a], sc.o_f[d, a], sc.o_lb[d, a], sc.o_ex[d, a]
    v2 = visited | (np.int64(1) << m)
    c = pb.cost[cur, m]
    total = c
    for i in range(n):
        lb, ex = _child_bound(m, v2, o_f[i], pb, tb, sc, ctr, lazy)
        o_lb[i] = lb
        o_ex[i] = 1 if ex else 0
        total += o_p[i] * lb
    sc.a_q[d][a] = total


@njit(cache=True)
def prepare_state(d, visited, found, pb, sc):  # pragma: no cover
    """Posterior of the state into depth ``d``, live-placement counts; return the candidates."""
    pl_obj, pl_mask = pb.pl_obj, pb.pl_mask
    post, nlive = sc.post[d], sc.nlive
    mask_posterior(pl_obj, pb.pl_prob, pl_mask, visited, found, sc.mass, post)
    nlive[:] = 0
    cand = np.int64(0)
    for j in range(len(post)):
        if post[j] > 0.0:
            cand |= pl_mask[j]
            nlive[pl_obj[j]] += 1
    return cand


@njit(cache=True)
def build_actions(d, cur, visited, found, pb, tb, sc, ctr, lazy):  # pragma: no cover
    """Fill every candidate move of the state at depth ``d``; return their number (``lazy``:
    as in :func:`_child_bound`)."""
    order, a_q = sc.order[d], sc.a_q[d]
    cand = prepare_state(d, visited, found, pb, sc)
    na = 0
    for m in range(pb.n_nodes):
        if (cand >> m) & 1:
            _build_action(d, na, cur, m, visited, found, pb, tb, sc, ctr, lazy)
            # insertion sort by the Q bound; equal bounds keep node order
            i = na
            while i > 0 and a_q[order[i - 1]] > a_q[na]:
                order[i] = order[i - 1]
                i -= 1
            order[i] = na
            na += 1
    sc.n_act[d] = na
    return na


@njit(cache=True)
def _popcount(x):  # pragma: no cover
    n = 0
    while x:
        x &= x - 1
        n += 1
    return n


@njit(cache=True, nogil=True)
def search(cur, visited, found, beta, d, observe, pb, tb, sc, ctr):  # pragma: no cover
    """Optimal expected remaining cost of a state if below ``beta`` (see the module docstring).

    With ``observe`` the node is a chance node: observe ``cur`` at no cost, then go on (the
    free look at the start node); nothing is stored for it. One self-recursive function,
    because numba cannot cache mutually recursive ones.

    A state's static bound is the table bound, raised by ``state_bound`` only at states with
    more than ``pb.state_bound_above`` unfound objects (with ``k``-subset tables: ``k +``
    :attr:`~sh_opt.exact._problem.SearchConfig.state_bound_gap`; without: every state); a
    child bound stored lazily (flag 2, :func:`_child_bound`) gets it when expanded.
    """
    key = np.int64(-1)
    lb0 = 0.0
    lazy = pb.lazy_bounds
    if observe:
        prepare_state(d, visited, found, pb, sc)
        _build_action(d, 0, cur, cur, visited, found, pb, tb, sc, ctr, lazy)
        sc.order[d][0] = 0
        na = 1
    else:
        if found == pb.full:
            return 0.0, True
        keys, vals, flags = tb.keys, tb.vals, tb.flags
        key = canonical_key(cur, visited, found, pb)
        i = _slot(keys, key)
        lb0 = -1.0
        pending = False
        fresh = True
        if keys[i] == key:
            if flags[i] == 1:
                return vals[i], True
            lb0 = vals[i]
            if lb0 >= beta:
                return lb0, False
            pending = flags[i] == 2  # the table bound alone: add state_bound now
            fresh = False
        ctr[C_EXPANDED] += 1
        if ctr[C_EXPANDED] >= ctr[C_MAX_EXPAND] or ctr[C_STOP]:
            ctr[C_ABORT] = 1
        if lb0 < 0.0:
            mask_posterior(pb.pl_obj, pb.pl_prob, pb.pl_mask, visited, found, sc.mass, sc.post[d])
            exact, first = single_object_value(cur, sc.post[d], found, pb, sc.order1, sc.best_order)
            if exact >= 0.0:  # one object left: the best fixed order is optimal
                _store(tb, ctr, key, exact, 1, first)
                return exact, True
            tv, t_exact = table_bound(cur, visited, found, pb)
            if t_exact:
                _store(tb, ctr, key, tv, 1, -1)
                return tv, True
            lb0 = tv
            pending = True
            if lazy and lb0 >= beta:  # (state_bound left pending: not needed here)
                _store(tb, ctr, key, lb0, 2, -1)
                return lb0, False
        if pending:
            if _popcount(pb.full & ~found) > pb.state_bound_above:
                if not fresh:  # (a fresh state's posterior is in place)
                    mask_posterior(pb.pl_obj, pb.pl_prob, pb.pl_mask, visited, found, sc.mass,
                                   sc.post[d])
                lb0 = max(state_bound(cur, sc.post[d], found, pb, sc), lb0)
            if lb0 >= beta:
                _store(tb, ctr, key, lb0, 0, -1)
                return lb0, False
        na = build_actions(d, cur, visited, found, pb, tb, sc, ctr, lazy)
    a_node, a_cost, a_q = sc.a_node[d], sc.a_cost[d], sc.a_q[d]
    a_nout, order = sc.a_nout[d], sc.order[d]
    o_p, o_f, o_lb, o_ex = sc.o_p, sc.o_f, sc.o_lb, sc.o_ex
    best = np.inf
    best_a = -1
    for r in range(na):
        a = order[r]
        bound = min(beta, best)
        if a_q[a] >= bound or ctr[C_ABORT] or ctr[C_FULL]:
            break
        # the move: outcomes in turn, each under the budget left by the others' bounds
        m = a_node[a]
        v2 = visited | (np.int64(1) << m)
        acc = a_q[a]
        ok = True
        for i in range(a_nout[a]):
            if o_ex[d, a, i]:
                continue
            if ctr[C_ABORT] or ctr[C_FULL]:
                ok = False
                break
            p = o_p[d, a, i]
            rest = acc - p * o_lb[d, a, i]
            value, ex = search(m, v2, o_f[d, a, i], (bound - rest) / p, d + 1, _NO,
                               pb, tb, sc, ctr)
            if value > o_lb[d, a, i]:
                o_lb[d, a, i] = value
            acc = rest + p * o_lb[d, a, i]
            if not ex:
                ok = False
                break
            o_ex[d, a, i] = 1
        if ok:
            acc = a_cost[a]
            for i in range(a_nout[a]):
                acc += o_p[d, a, i] * o_lb[d, a, i]
            a_q[a] = acc
            if acc < best:
                best = acc
                best_a = a
        elif acc > a_q[a]:
            a_q[a] = acc
    complete = not (ctr[C_ABORT] or ctr[C_FULL])  # else unsettled moves may remain
    if complete and best < beta:
        if not observe:
            _store(tb, ctr, key, best, 1, a_node[best_a])
        return best, True
    lb = np.inf
    for a in range(na):
        lb = min(lb, a_q[a])
    lb = max(lb, lb0)
    if not observe:
        _store(tb, ctr, key, lb, 0, -1)
    return lb, False


@njit(cache=True, nogil=True)
def policy_value(  # pragma: no cover
    cur, visited, found, d, observe, pb, memo, ov, bt, ev, sc, ctr, frozen
):
    """Exact expected remaining cost of the *hybrid* policy; records its moves in ``ev``.

    The hybrid policy takes the move of the override table ``ov`` where it has one (the
    improved moves of :func:`improved_value`; an empty table: none), else the memo's optimal
    move where the memo holds an exact value, and otherwise the move with the least Q bound
    (one-step look-ahead on the lower bound).
    The look-ahead reads its child bounds from the table ``bt`` (the memo, or an empty table
    for the bounds alone). ``observe`` as in :func:`search`; ``ctr`` are the counters of
    ``ev``; ``frozen`` are counters with no room, so that ``bt`` gets no new entries.
    """
    key = np.int64(-1)
    if observe:
        prepare_state(d, visited, found, pb, sc)
        _build_action(d, 0, cur, cur, visited, found, pb, bt, sc, frozen, _NO)
        a = 0
    else:
        if found == pb.full:
            return 0.0
        key = canonical_key(cur, visited, found, pb)
        ek = ev.keys
        i = _slot(ek, key)
        if ek[i] == key:
            return ev.vals[i]
        if ctr[C_FULL] or ctr[C_STOP]:
            return np.nan
        j = _slot(ov.keys, key)
        if ov.keys[j] == key:
            mv = ov.acts[j]
        else:
            j = _slot(memo.keys, key)
            mv = memo.acts[j] if memo.keys[j] == key and memo.flags[j] == 1 else -1
        a = 0
        if mv >= 0 and (prepare_state(d, visited, found, pb, sc) >> mv) & 1:
            _outcomes(d, 0, cur, mv, found, pb, sc)  # the memo's optimal move: no bounds
        else:
            build_actions(d, cur, visited, found, pb, bt, sc, frozen, _NO)
            a = sc.order[d][0]
    m = sc.a_node[d][a]
    v2 = visited | (np.int64(1) << m)
    value = sc.a_cost[d][a]
    for i in range(sc.a_nout[d][a]):
        value += sc.o_p[d, a, i] * policy_value(
            m, v2, sc.o_f[d, a, i], d + 1, _NO, pb, memo, ov, bt, ev, sc, ctr, frozen
        )
    if not observe:
        _store(ev, ctr, key, value, 1, m)
    return value


@njit(cache=True, nogil=True)
def greedy_value(cur, visited, found, d, observe, pb, ev, sc, ctr):  # pragma: no cover
    """Exact expected remaining cost of the *ratio* policy; records its moves in ``ev``.

    The ratio policy moves to the candidate node with the least travel cost per expected
    number of unfound objects seen there (ties: the lowest solver index). It reads no bound,
    so its evaluation costs a few microseconds per state: the incumbent that every solve
    evaluates, whatever its time limit. ``observe``, ``ctr`` (the counters of ``ev``) as in
    :func:`policy_value`; returns NaN once ``ev`` is full or ``C_STOP`` is set.
    """
    key = np.int64(-1)
    if observe:
        prepare_state(d, visited, found, pb, sc)
        m = cur
    else:
        if found == pb.full:
            return 0.0
        key = canonical_key(cur, visited, found, pb)
        ek = ev.keys
        i = _slot(ek, key)
        if ek[i] == key:
            return ev.vals[i]
        if ctr[C_FULL] or ctr[C_STOP]:
            return np.nan
        cand = prepare_state(d, visited, found, pb, sc)
        post = sc.post[d]
        m = -1
        best = np.inf
        for g in range(pb.n_nodes):
            if not (cand >> g) & 1:
                continue
            mass = 0.0
            for r in range(pb.node_ptr[g], pb.node_ptr[g + 1]):
                mass += post[pb.node_pl[r]]
            ratio = pb.cost[cur, g] / mass
            if m < 0 or ratio < best:
                best = ratio
                m = g
    n = _outcomes(d, 0, cur, m, found, pb, sc)
    v2 = visited | (np.int64(1) << m)
    value = pb.cost[cur, m]
    for i in range(n):
        value += sc.o_p[d, 0, i] * greedy_value(m, v2, sc.o_f[d, 0, i], d + 1, _NO, pb, ev, sc,
                                                ctr)
    if not observe:
        _store(ev, ctr, key, value, 1, m)
    return value


@njit(cache=True, nogil=True)
def improved_value(  # pragma: no cover
    cur, visited, found, d, observe, level, width, pb, memo, bt, ev, iv, sc, ctr, ictr, frozen
):
    """One-step policy improvement of the hybrid policy at the top states; moves into ``iv``.

    At a state whose visited support nodes that still matter (``V & U(F)``, a part of the
    canonical key) number at most ``level`` and whose memo entry is not exact, every move is
    valued by its cost plus the expected value of its children (improved again, or the
    hybrid policy of :func:`policy_value` with the improved moves found so far as its
    overrides, memoised in ``ev``) and the least is kept in ``iv``. Only the ``width`` moves
    of least Q lower bound are valued (the hybrid's own move is the first), and a move
    whose Q lower bound is not below the best value found is skipped (its value cannot be
    less). Elsewhere the value is the hybrid policy's. The returned value
    guides the choice only: the caller evaluates the resulting policy exactly. ``ctr`` are the
    counters of ``ev`` (C_STOP, C_FULL: NaN), ``ictr`` those of ``iv``, ``frozen`` as in
    :func:`policy_value`.
    """
    key = np.int64(-1)
    if observe:
        prepare_state(d, visited, found, pb, sc)
        n = _outcomes(d, 0, cur, cur, found, pb, sc)
        v2 = visited | (np.int64(1) << cur)
        value = 0.0
        for i in range(n):
            value += sc.o_p[d, 0, i] * improved_value(cur, v2, sc.o_f[d, 0, i], d + 1, _NO,
                                                      level, width, pb, memo, bt, ev, iv, sc,
                                                      ctr,
                                                      ictr, frozen)
        return value
    if found == pb.full:
        return 0.0
    key = canonical_key(cur, visited, found, pb)
    union = np.int64(0)
    for k in range(pb.n_obj):
        if not (found >> k) & 1:
            union |= pb.obj_support[k]
    j = _slot(memo.keys, key)
    settled = memo.keys[j] == key and memo.flags[j] == 1
    if settled or _popcount(visited & union) > level:
        return policy_value(cur, visited, found, d, _NO, pb, memo, iv, bt, ev, sc, ctr, frozen)
    i = _slot(iv.keys, key)
    if iv.keys[i] == key:
        return iv.vals[i]
    if ctr[C_FULL] or ctr[C_STOP] or ictr[C_FULL]:
        return np.nan
    na = build_actions(d, cur, visited, found, pb, bt, sc, frozen, _NO)
    best = np.inf
    best_m = -1
    for r in range(min(na, width)):
        a = sc.order[d][r]
        if sc.a_q[d][a] >= best:
            break
        m = sc.a_node[d][a]
        v2 = visited | (np.int64(1) << m)
        value = sc.a_cost[d][a]
        for o in range(sc.a_nout[d][a]):
            value += sc.o_p[d, a, o] * improved_value(m, v2, sc.o_f[d, a, o], d + 1, _NO, level,
                                                      width, pb, memo, bt, ev, iv, sc, ctr, ictr,
                                                      frozen)
        if ctr[C_FULL] or ctr[C_STOP] or ictr[C_FULL]:
            return np.nan
        if value < best:
            best = value
            best_m = m
    _store(iv, ictr, key, best, 1, best_m)
    return best
