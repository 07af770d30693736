"""Compiled belief core of ``table-rollout`` (numba; imported on first use only).

States are ``(cur, visited, found)`` in the *local* numbering of
:class:`~sh_opt.policies._rollout_core.HuntArrays` (the support nodes in node order, then the
start): the robot's node, the bitmask of observed nodes and the bitmask of found objects.
The posterior of a state is :func:`sh_opt.belief.mask_posterior` compiled here from the same
source (Bayes' rule stays in ``belief.py``); the outcome distribution of looking at a node is
the one of :func:`sh_opt.belief.outcome_distribution` (objects independent: one factor per
object that may be seen there; certain when no live placement avoids the node). Both are
checked equal to ``belief.py`` by ``tests/policies/test_rollout_core.py``, and
:func:`table_value` to :func:`sh_opt.exact.tablebase.table_bound`.

Values (``formulations/anytime.md``, section 7):

- :func:`base_value`: the exact expected cost ``J`` of finishing with a *table-completed* base
  policy: a base rule (:data:`~sh_opt.policies._rollout_core.BASE_NAMES`) while more objects
  are unfound than one sub-hunt table holds, the tables' optimal move once they hold them all
  (there ``J`` is the tabled optimum itself). Memoised on the canonical key (visited nodes
  outside the support of the unfound objects no longer matter) in a typed dict that lives as
  long as the prepared policy; an explicit stack instead of recursion.
- :func:`q_values`: ``Q1(a) = first[a] + sum_m p(m) min_i J_i(a, m)`` for every candidate
  ``a``, and ``Q2`` (one more minimum over the successor's candidates) for the ``top`` best.

Speed note: numba passes a NamedTuple of arrays by value and counts references to every array
in it at each call that is not inlined (measured: 0.4-0.9 us per call with the 24 arrays of
:class:`HuntArrays`), so the helpers are inlined and the base recursion is a loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types
from numba.typed import Dict

from ..belief import mask_posterior as _mask_posterior_py
from ._rollout_core import BASE_NAMES

__all__ = ["mask_posterior", "new_memo", "posterior", "outcomes", "base_choice", "base_value",
           "q_values", "canonical_key", "table_value", "N_RULES", "N_TAGS"]

mask_posterior = njit(cache=True, inline="always")(_mask_posterior_py)

#: Number of base rules.
N_RULES = len(BASE_NAMES)
#: Memo tags: one per base rule (its ``J``), ``N_RULES`` for ``V1``, ``N_RULES + 1`` for
#: ``V2``; the memo key is
#: ``canonical key * N_TAGS + tag``.
N_TAGS = N_RULES + 2
_REL = 1e-9
_INLINE = {"cache": True, "inline": "always"}


def new_memo():
    """An empty memo: ``canonical key * N_TAGS + tag -> value``."""
    return Dict.empty(key_type=types.int64, value_type=types.float64)


@njit(**_INLINE)
def canonical_key(cur, visited, found, d):  # pragma: no cover
    """``((found * n + cur) << n) | (visited & U)``, ``U`` the support of the unfound objects."""
    return _key_a(cur, visited, found, d.n_obj, d.n_nodes, d.obj_support)


@njit(**_INLINE)
def posterior(visited, found, d, mass, post, nlive):  # pragma: no cover
    """Posterior of every placement (``mask_posterior``) and the live count per object."""
    _posterior_a(visited, found, d.pl_obj, d.pl_prob, d.pl_mask, mass, post, nlive)


@njit(**_INLINE)
def outcomes(a, post, nlive, d, hit, nhit, out_p, out_m, row):  # pragma: no cover
    """The outcome distribution of looking at local node ``a``: fills row ``row`` of
    ``out_p``/``out_m`` (probability, mask of the objects seen) and returns their number
    (:func:`_outcomes_a` on the arrays of ``d``: the arithmetic is written once)."""
    return _outcomes_a(a, post, nlive, d.n_obj, d.node_ptr, d.node_pl, d.pl_obj, hit, nhit,
                       out_p, out_m, row)


@njit(**_INLINE)
def p_any(post, d, pany):  # pragma: no cover
    """``p_any`` of every local node: ``1 - prod_o (1 - P(o seen there))`` (0: nothing left).

    The placements of a node (``node_pl``) are in placement order, so grouped by object.
    """
    _p_any_a(post, d.n_nodes, d.node_ptr, d.node_pl, d.pl_obj, pany)


# ---------------------------------------------------------------------- the sub-hunt tables
@njit(**_INLINE)
def digit(o, visited, found, d):  # pragma: no cover
    """Object ``o``'s digit in the tables: its observed pattern's rank, ``radix - 1`` if found."""
    if (found >> o) & 1:
        return d.sub_radix[o] - 1
    obj_nodes = d.sub_obj_nodes
    p = np.int64(0)
    for i in range(d.sub_obj_ns[o]):
        if (visited >> obj_nodes[o, i]) & 1:
            p |= np.int64(1) << i
    return d.sub_pat2dig[o, p]


@njit(**_INLINE)
def table_value(s, cur, visited, found, d):  # pragma: no cover
    """The optimum of tabled sub-hunt ``s`` at a state (the addressing of
    :mod:`sh_opt.exact.tablebase`: mixed-radix digits, the robot's node lowest)."""
    stride = d.sub_stride
    code = np.int64(0)
    for o in range(d.n_obj):
        st = stride[s, o]
        if st != 0:
            code += digit(o, visited, found, d) * st
    return d.sub_values[d.sub_offset[s] + code * d.n_nodes + cur]


@njit(**_INLINE)
def exact_table(cur, visited, found, d):  # pragma: no cover
    """The tabled optimum if one tabled sub-hunt holds every unfound object, else -1."""
    if d.sub_k == 0:
        return -1.0
    s = d.sub_lookup[d.full & ~found]
    if s < 0:
        return -1.0
    return table_value(s, cur, visited, found, d)


@njit(**_INLINE)
def bound(cur, visited, found, d):  # pragma: no cover
    """Lower bound on the optimal cost-to-go: the tabled optimum where exact, else the best
    tabled sub-hunt of unfound objects (0 without tables), as ``table_bound`` computes it."""
    if found == d.full or d.sub_k == 0:
        return 0.0
    s = d.sub_lookup[d.full & ~found]
    if s >= 0:
        return table_value(s, cur, visited, found, d)
    masks = d.sub_masks
    best = 0.0
    for s in range(len(masks)):
        if masks[s] & found:
            continue
        v = table_value(s, cur, visited, found, d)
        if v > best:
            best = v
    return best


# ---------------------------------------------------------------------- base rules
@njit(**_INLINE)
def _cheap_rule(rule, first, post, d, pany, nexp):  # pragma: no cover
    """Rules 0-2: least travel cost over ``p_any`` / nearest / least cost over expected finds.

    Ties: relative 1e-9, then shorter travel, then node order.
    """
    p_any(post, d, pany)
    if rule == 2:
        node_ptr, node_pl = d.node_ptr, d.node_pl
        for a in range(d.n_nodes):
            nexp[a] = 0.0
            for r in range(node_ptr[a], node_ptr[a + 1]):
                nexp[a] += post[node_pl[r]]
    best = -1
    bs = np.inf
    bc = np.inf
    for a in range(d.n_nodes):
        if pany[a] <= 0.0:
            continue
        c = first[a]
        if rule == 0:
            s = c / pany[a]
        elif rule == 1:
            s = c
        else:
            s = c / nexp[a]
        if best < 0 or s < bs - _REL * abs(bs) or (s <= bs + _REL * abs(bs) and c < bc):
            best = a
            bs = s
            bc = c
    return best


@njit(**_INLINE)
def state_codes(visited, found, d, sc):  # pragma: no cover
    """Every object's table digit at a state (``sc.dig``) and the address (``sc.code``, the
    mixed-radix code without the robot's node) of every tabled sub-hunt of unfound objects
    (-1 for one that holds a found object): what :func:`table_value` computes, once per state.
    """
    dig, code = sc.dig, sc.code
    for o in range(d.n_obj):
        dig[o] = digit(o, visited, found, d)
    masks, stride = d.sub_masks, d.sub_stride
    for s in range(len(masks)):
        if masks[s] & found:
            code[s] = -1
            continue
        c = np.int64(0)
        for o in range(d.n_obj):
            st = stride[s, o]
            if st != 0:
                c += dig[o] * st
        code[s] = c


@njit(**_INLINE)
def successor_bounds(visited, found, post, nlive, pany, d, sc, n_hard):  # pragma: no cover
    """Tabled lower bounds on the cost-to-go after every look: for each local node ``a`` with
    ``pany[a] > 0``, its outcomes (``sc.g_n[a]``, ``sc.g_p[a]``, ``sc.g_m[a]``) and, in
    ``sc.g_lb[a, i]``, :func:`bound` of the successor of outcome ``i`` (-1 where every object
    is found) — except that with ``n_hard > 0`` an outcome without a find gets the best of the
    ``n_hard`` sub-hunts ``sc.hard_i`` (``table-greedy``'s bound) instead.

    The same numbers as calling :func:`bound` per successor (the same integer addresses, the
    same maximum), computed faster: :func:`state_codes` (called first, by the caller) gives
    every sub-hunt's address at the state, a look at ``a`` changes only the digits of the
    unfound objects that may be seen at ``a`` (added as deltas), and the maxima over all
    sub-hunts run sub-hunt by sub-hunt, so the values read for the successive ``a`` are
    neighbours in memory (the tables store the robot's node lowest).
    """
    n, full = d.n_nodes, d.full
    masks, stride, off, vals, lookup = (d.sub_masks, d.sub_stride, d.sub_offset, d.sub_values,
                                        d.sub_lookup)
    of_node = d.obj_support_of_node
    dig, code, hard_i = sc.dig, sc.code, sc.hard_i
    g_p, g_m, g_n, g_lb = sc.g_p, sc.g_m, sc.g_n, sc.g_lb
    g_ncg, g_cgo, g_cgd, pend_a, pend_i = sc.g_ncg, sc.g_cgo, sc.g_cgd, sc.pend_a, sc.pend_i
    pend_m, pend_lb, pend_nc, pend_o, pend_d = (sc.pend_m, sc.pend_lb, sc.pend_nc, sc.pend_o,
                                                sc.pend_d)
    run_lo = sc.run_lo
    tabled = d.sub_k > 0
    n_pend = 0
    for a in range(n):
        g_n[a] = 0
        if pany[a] <= 0.0:
            continue
        n_out = outcomes(a, post, nlive, d, sc.hit, sc.nhit, g_p, g_m, a)
        g_n[a] = n_out
        vis = visited | (np.int64(1) << a)
        chg = of_node[a] & ~found
        nc = 0
        if tabled:
            for o in range(d.n_obj):
                if (chg >> o) & 1:
                    dd = digit(o, vis, found, d) - dig[o]
                    if dd != 0:
                        g_cgo[a, nc] = o
                        g_cgd[a, nc] = dd
                        nc += 1
        g_ncg[a] = nc
        for i in range(n_out):
            m = g_m[a, i]
            f = found | m
            if f == full:
                g_lb[a, i] = -1.0
                continue
            if not tabled:
                g_lb[a, i] = 0.0
                continue
            s = lookup[full & ~f]
            if s >= 0:
                g_lb[a, i] = table_value(s, a, vis, f, d)
                continue
            if n_hard > 0 and not (m & ~found):
                lb = 0.0
                for h in range(n_hard):
                    s = hard_i[h]
                    if s < 0:
                        break
                    c = code[s]
                    for j in range(nc):
                        c += g_cgd[a, j] * stride[s, g_cgo[a, j]]
                    v = vals[off[s] + c * n + a]
                    if v > lb:
                        lb = v
                g_lb[a, i] = lb
                continue
            g_lb[a, i] = 0.0
            # pending, kept sorted by the outcome's mask (insertion): runs of one mask
            r = n_pend
            while r > 0 and pend_m[r - 1] > m:
                pend_a[r], pend_i[r], pend_m[r] = pend_a[r - 1], pend_i[r - 1], pend_m[r - 1]
                r -= 1
            pend_a[r], pend_i[r], pend_m[r] = a, i, m
            n_pend += 1
    if n_pend == 0:
        return
    # The maxima over every sub-hunt of the pending outcomes. A sub-hunt that holds an object
    # found in the outcome is skipped (once per run of one mask), so the changed digits of
    # the found objects never matter; only those of the other changed objects are added
    # (``pend_nc``/``pend_o``/``pend_d``). The same values as reading each pending outcome's
    # address ``off[s] + c n + a`` sub-hunt by sub-hunt (integer arithmetic), in another
    # order; a maximum does not depend on the order.
    n_run = 0
    for r in range(n_pend):
        a = pend_a[r]
        m = pend_m[r]
        pend_lb[r] = 0.0
        nc = 0
        for j in range(g_ncg[a]):
            o = g_cgo[a, j]
            if not (m >> o) & 1:
                pend_o[r, nc] = o
                pend_d[r, nc] = g_cgd[a, j] * n
                nc += 1
        pend_nc[r] = nc
        if r == 0 or m != pend_m[r - 1]:
            run_lo[n_run] = r
            n_run += 1
    run_lo[n_run] = n_pend
    for s in range(len(masks)):
        cs = code[s]
        if cs < 0:
            continue
        ms = masks[s]
        row = off[s] + cs * n
        for g in range(n_run):
            lo = run_lo[g]
            if ms & pend_m[lo]:
                continue
            for r in range(lo, run_lo[g + 1]):
                x = row + pend_a[r]
                for j in range(pend_nc[r]):
                    x += pend_d[r, j] * stride[s, pend_o[r, j]]
                v = vals[x]
                if v > pend_lb[r]:
                    pend_lb[r] = v
    for r in range(n_pend):
        g_lb[pend_a[r], pend_i[r]] = pend_lb[r]


@njit(**_INLINE)
def _table_rule(cur, first, visited, found, post, nlive, d, sc):  # pragma: no cover
    """Rule 3 (``table-greedy``): least ``first[a] + sum_m p(m) LB(a, m)``, ``LB`` a tabled
    lower bound of the successor: after a find the best tabled sub-hunt of the unfound objects
    (:func:`bound`); when nothing is found the best of the ``len(sc.hard_i)`` sub-hunts that
    are hardest at this state (ranked by their optimum at the robot's node; all of them if
    there are fewer). The optimal move once one table holds the unfound objects. Ties as in
    :func:`_cheap_rule`. The bounds come from :func:`successor_bounds`.
    """
    masks = d.sub_masks
    n_sub = len(masks)
    n = d.n_nodes
    off, vals = d.sub_offset, d.sub_values
    hard_i, hard_v, pany = sc.hard_i, sc.hard_v, sc.pany
    n_hard = len(hard_i)
    state_codes(visited, found, d, sc)
    code = sc.code
    for i in range(n_hard):
        hard_i[i] = -1
        hard_v[i] = -1.0
    for s in range(n_sub):
        if code[s] < 0:
            continue
        v = vals[off[s] + code[s] * n + cur]
        if v > hard_v[n_hard - 1]:
            j = n_hard - 1
            while j > 0 and hard_v[j - 1] < v:
                hard_v[j] = hard_v[j - 1]
                hard_i[j] = hard_i[j - 1]
                j -= 1
            hard_v[j] = v
            hard_i[j] = s
    p_any(post, d, pany)
    successor_bounds(visited, found, post, nlive, pany, d, sc, n_hard)
    g_p, g_lb = sc.g_p, sc.g_lb
    best = -1
    bs = np.inf
    bc = np.inf
    for a in range(n):
        if pany[a] <= 0.0:
            continue
        tot = 0.0
        for i in range(sc.g_n[a]):
            if g_lb[a, i] >= 0.0:
                tot += g_p[a, i] * g_lb[a, i]
        c = first[a]
        score = c + tot
        if (best < 0 or score < bs - _REL * abs(bs)
                or (score <= bs + _REL * abs(bs) and c < bc)):
            best = a
            bs = score
            bc = c
    return best


@njit(**_INLINE)
def base_choice(rule, cur, visited, found, first, post, nlive, d, sc):  # pragma: no cover
    """The move of base rule ``rule`` (index into ``BASE_NAMES``) at a state: a local node.

    ``first[a]`` is the travel cost from the robot to local node ``a``; ``table-greedy``
    falls back to ``prob-prox`` on an instance without tables.
    """
    if rule <= 2 or d.sub_k == 0:
        return _cheap_rule(rule if rule <= 2 else 0, first, post, d, sc.pany, sc.nexp)
    return _table_rule(cur, first, visited, found, post, nlive, d, sc)


@njit(**_INLINE)
def _push(top, base, cur, visited, found, key, d, sc, post, nlive):  # pragma: no cover
    """Open the frame of a state at row ``top``: the base's move and its outcomes."""
    posterior(visited, found, d, sc.mass, post, nlive)
    a = base_choice(base, cur, visited, found, d.cost[cur], post, nlive, d, sc)
    n_out = outcomes(a, post, nlive, d, sc.hit, sc.nhit, sc.out_p, sc.out_m, top)
    return a, n_out


@njit(cache=True)
def base_value(base, cur, visited, found, d, memo, sc):  # pragma: no cover
    """Exact expected cost of finishing with the table-completed base ``base`` (memoised).

    ``J(s) = e[cur, a] + sum_m p(m) J(a, visited + a, found + m)``, ``a`` the base's move,
    ``J = 0`` once every object is found and the tabled optimum once one table holds the
    unfound objects; evaluated depth first on an explicit stack (one frame per move). The
    cheap rules run in :func:`_cheap_value` (the same numbers, about twice as fast).
    """
    full = d.full
    if found == full:
        return 0.0
    if base <= 2 or d.sub_k == 0:
        return _cheap_value(base if base <= 2 else 0, cur, visited, found, d, memo, sc, base)
    return _table_base_value(base, cur, visited, found, d, memo, sc)


@njit(cache=True)
def _table_base_value(base, cur, visited, found, d, memo, sc):  # pragma: no cover
    """:func:`base_value` of ``table-greedy`` (with tables; ``found`` not ``full``)."""
    full = d.full
    t = exact_table(cur, visited, found, d)
    if t >= 0.0:
        return t
    key = canonical_key(cur, visited, found, d) * N_TAGS + base
    v = memo.get(key, -1.0)
    if v >= 0.0:
        return v
    f_cur, f_vis, f_found, f_act = sc.f_cur, sc.f_vis, sc.f_found, sc.f_act
    f_key, f_i, f_nout, f_tot = sc.f_key, sc.f_i, sc.f_nout, sc.f_tot
    out_p, out_m, post, nlive = sc.out_p, sc.out_m, sc.post, sc.nlive
    cost = d.cost
    top = 0
    a, n_out = _push(0, base, cur, visited, found, key, d, sc, post, nlive)
    f_cur[0], f_vis[0], f_found[0], f_act[0] = cur, visited | (np.int64(1) << a), found, a
    f_key[0], f_i[0], f_nout[0], f_tot[0] = key, 0, n_out, 0.0
    while True:
        i = f_i[top]
        if i < f_nout[top]:
            f_i[top] = i + 1
            a = f_act[top]
            vis = f_vis[top]
            f = f_found[top] | out_m[top, i]
            p = out_p[top, i]
            if f == full:
                continue
            t = exact_table(a, vis, f, d)
            if t >= 0.0:
                f_tot[top] += p * t
                continue
            k = canonical_key(a, vis, f, d) * N_TAGS + base
            v = memo.get(k, -1.0)
            if v >= 0.0:
                f_tot[top] += p * v
                continue
            top += 1
            b, n_out = _push(top, base, a, vis, f, k, d, sc, post, nlive)
            f_cur[top], f_vis[top], f_found[top], f_act[top] = a, vis | (np.int64(1) << b), f, b
            f_key[top], f_i[top], f_nout[top], f_tot[top] = k, 0, n_out, 0.0
            continue
        v = cost[f_cur[top], f_act[top]] + f_tot[top]
        memo[f_key[top]] = v
        if top == 0:
            return v
        top -= 1
        f_tot[top] += out_p[top, f_i[top] - 1] * v


@njit(cache=True)
def _cheap_value(rule, cur, visited, found, d, memo, sc, tag):  # pragma: no cover
    """:func:`base_value` of cheap rule ``rule`` (memo tag ``tag``): the same loop with every
    array read out of ``d`` and ``sc`` once, before it starts, and the per-state steps
    written on those arrays (:func:`_posterior_a`, :func:`_cheap_move_a`,
    :func:`_outcomes_a`, :func:`_exact_a`, :func:`_key_a`: the arithmetic of
    :func:`posterior`, :func:`_cheap_rule`, :func:`outcomes`, :func:`exact_table` and
    :func:`canonical_key` in the same order, so the same numbers bit for bit; tested equal).

    Why: numba counts references to an array each time it is read out of a NamedTuple or
    sliced to a row (out-of-line atomic calls), and in :func:`base_value`'s loop these
    counts were about half of the time of a cheap rule's state (1.7 against 0.9 us per state
    at 24 support; ``formulations/anytime.md``, section 7, "Reference counts"). The
    ``table-greedy`` states keep :func:`base_value`'s loop: written this way they measured
    slower (8 against 5.2 us per state), for reasons not found.
    """
    n_obj, n, full, sub_k = d.n_obj, d.n_nodes, d.full, d.sub_k
    cost, pl_obj, pl_prob, pl_mask = d.cost, d.pl_obj, d.pl_prob, d.pl_mask
    obj_support, node_ptr, node_pl = d.obj_support, d.node_ptr, d.node_pl
    lookup, stride, offset, values = d.sub_lookup, d.sub_stride, d.sub_offset, d.sub_values
    radix, obj_nodes, obj_ns, pat2dig = d.sub_radix, d.sub_obj_nodes, d.sub_obj_ns, d.sub_pat2dig
    t = _exact_a(cur, visited, found, full, n_obj, n, sub_k, lookup, stride, offset, values,
                 radix, obj_nodes, obj_ns, pat2dig)
    if t >= 0.0:
        return t
    key = _key_a(cur, visited, found, n_obj, n, obj_support) * N_TAGS + tag
    v = memo.get(key, -1.0)
    if v >= 0.0:
        return v
    f_cur, f_vis, f_found, f_act = sc.f_cur, sc.f_vis, sc.f_found, sc.f_act
    f_key, f_i, f_nout, f_tot = sc.f_key, sc.f_i, sc.f_nout, sc.f_tot
    out_p, out_m, post, nlive, mass = sc.out_p, sc.out_m, sc.post, sc.nlive, sc.mass
    pany, nexp, hit, nhit = sc.pany, sc.nexp, sc.hit, sc.nhit
    top = 0
    s_cur, s_vis, s_found, s_key = cur, visited, found, key  # the state to open (s_key >= 0)
    while True:
        if s_key >= 0:  # open its frame at row top: the rule's move and its outcomes
            _posterior_a(s_vis, s_found, pl_obj, pl_prob, pl_mask, mass, post, nlive)
            a = _cheap_move_a(rule, s_cur, cost, post, n, node_ptr, node_pl, pl_obj, pany, nexp)
            n_out = _outcomes_a(a, post, nlive, n_obj, node_ptr, node_pl, pl_obj, hit, nhit,
                                out_p, out_m, top)
            f_cur[top], f_vis[top], f_found[top], f_act[top] = (s_cur, s_vis | (np.int64(1) << a),
                                                                s_found, a)
            f_key[top], f_i[top], f_nout[top], f_tot[top] = s_key, 0, n_out, 0.0
            s_key = -1
        i = f_i[top]
        if i < f_nout[top]:
            f_i[top] = i + 1
            a = f_act[top]
            vis = f_vis[top]
            f = f_found[top] | out_m[top, i]
            p = out_p[top, i]
            if f == full:
                continue
            t = _exact_a(a, vis, f, full, n_obj, n, sub_k, lookup, stride, offset, values,
                         radix, obj_nodes, obj_ns, pat2dig)
            if t >= 0.0:
                f_tot[top] += p * t
                continue
            k = _key_a(a, vis, f, n_obj, n, obj_support) * N_TAGS + tag
            v = memo.get(k, -1.0)
            if v >= 0.0:
                f_tot[top] += p * v
                continue
            top += 1
            s_cur, s_vis, s_found, s_key = a, vis, f, k
            continue
        v = cost[f_cur[top], f_act[top]] + f_tot[top]
        memo[f_key[top]] = v
        if top == 0:
            return v
        top -= 1
        f_tot[top] += out_p[top, f_i[top] - 1] * v


# The per-state steps on arrays: _cheap_value calls them directly with arrays it read out of
# ``d`` once (see its docstring); canonical_key, posterior, p_any and outcomes unpack ``d``
# and call them, so each step's arithmetic is written once (outcomes takes a 2-D out_p/out_m
# and a row, as _outcomes_a: its callers pass the whole array, never a sliced row).
# _cheap_rule (a ``first`` row) and exact_table (via table_value, shared with bound) keep
# their own NamedTuple forms: slicing a row or reading a 2-D row per call is the
# reference-count cost _cheap_value avoids.
@njit(**_INLINE)
def _key_a(cur, visited, found, n_obj, n, obj_support):  # pragma: no cover
    """:func:`canonical_key`."""
    union = np.int64(0)
    for k in range(n_obj):
        if not (found >> k) & 1:
            union |= obj_support[k]
    return ((found * n + cur) << n) | (visited & union)


@njit(**_INLINE)
def _p_any_a(post, n, node_ptr, node_pl, pl_obj, pany):  # pragma: no cover
    """:func:`p_any` on the arrays."""
    for a in range(n):
        acc = 1.0
        last = -1
        s = 0.0
        for r in range(node_ptr[a], node_ptr[a + 1]):
            j = node_pl[r]
            o = pl_obj[j]
            if o != last:
                if last >= 0:
                    acc *= 1.0 - min(s, 1.0)
                last = o
                s = 0.0
            s += post[j]
        if last >= 0:
            acc *= 1.0 - min(s, 1.0)
        pany[a] = max(1.0 - acc, 0.0)


@njit(**_INLINE)
def _posterior_a(visited, found, pl_obj, pl_prob, pl_mask, mass, post, nlive):  # pragma: no cover
    """:func:`posterior` (``mask_posterior`` itself, then the live counts)."""
    mask_posterior(pl_obj, pl_prob, pl_mask, visited, found, mass, post)
    for o in range(len(nlive)):
        nlive[o] = 0
    for j in range(len(post)):
        if post[j] > 0.0:
            nlive[pl_obj[j]] += 1


@njit(**_INLINE)
def _outcomes_a(a, post, nlive, n_obj, node_ptr, node_pl, pl_obj, hit, nhit, out_p, out_m,
                row):  # pragma: no cover
    """The outcome distribution of looking at local node ``a``, into row ``row`` of
    ``out_p``/``out_m`` (the one implementation; :func:`outcomes` is its form on ``d``)."""
    for o in range(n_obj):
        hit[o] = 0.0
        nhit[o] = 0
    for r in range(node_ptr[a], node_ptr[a + 1]):
        j = node_pl[r]
        if post[j] > 0.0:
            o = pl_obj[j]
            hit[o] += post[j]
            nhit[o] += 1
    n_out = 1
    out_p[row, 0] = 1.0
    out_m[row, 0] = 0
    for o in range(n_obj):
        if nhit[o] == 0:
            continue
        bit = np.int64(1) << o
        q = min(hit[o], 1.0)
        if q >= 1.0 or nhit[o] == nlive[o]:
            for i in range(n_out):
                out_m[row, i] |= bit
        else:
            for i in range(n_out):
                out_p[row, n_out + i] = out_p[row, i] * q
                out_m[row, n_out + i] = out_m[row, i] | bit
                out_p[row, i] = out_p[row, i] * (1.0 - q)
            n_out *= 2
    return n_out


@njit(**_INLINE)
def _cheap_move_a(rule, cur, cost, post, n, node_ptr, node_pl, pl_obj, pany,
                  nexp):  # pragma: no cover
    """:func:`_cheap_rule` from local node ``cur`` (``first = cost[cur]``), with
    :func:`p_any`."""
    _p_any_a(post, n, node_ptr, node_pl, pl_obj, pany)
    if rule == 2:
        for a in range(n):
            nexp[a] = 0.0
            for r in range(node_ptr[a], node_ptr[a + 1]):
                nexp[a] += post[node_pl[r]]
    best = -1
    bs = np.inf
    bc = np.inf
    for a in range(n):
        if pany[a] <= 0.0:
            continue
        c = cost[cur, a]
        if rule == 0:
            s = c / pany[a]
        elif rule == 1:
            s = c
        else:
            s = c / nexp[a]
        if best < 0 or s < bs - _REL * abs(bs) or (s <= bs + _REL * abs(bs) and c < bc):
            best = a
            bs = s
            bc = c
    return best


@njit(**_INLINE)
def _exact_a(cur, visited, found, full, n_obj, n, sub_k, lookup, stride, offset, values, radix,
             obj_nodes, obj_ns, pat2dig):  # pragma: no cover
    """:func:`exact_table` (with :func:`table_value` and :func:`digit`)."""
    if sub_k == 0:
        return -1.0
    s = lookup[full & ~found]
    if s < 0:
        return -1.0
    code = np.int64(0)
    for o in range(n_obj):
        st = stride[s, o]
        if st != 0:
            if (found >> o) & 1:
                dg = radix[o] - 1
            else:
                pat = np.int64(0)
                for i in range(obj_ns[o]):
                    if (visited >> obj_nodes[o, i]) & 1:
                        pat |= np.int64(1) << i
                dg = pat2dig[o, pat]
            code += dg * st
    return values[offset[s] + code * n + cur]


@njit(**_INLINE)
def min_base_value(cur, visited, found, d, memo, bases, sc):  # pragma: no cover
    """``V0``: the least of the bases' exact values ``J`` at a state.

    Inlined; the done state, the tables and the memo are looked at before the loop of
    :func:`base_value` is called (what it would return first), and the loop is called
    directly: a call passes ``d`` and ``sc`` by value, i.e. counts references to their 60
    arrays, and most values asked for here are already in the memo."""
    if found == d.full:
        return 0.0
    t = exact_table(cur, visited, found, d)
    if t >= 0.0:
        return t
    ck = canonical_key(cur, visited, found, d) * N_TAGS
    best = np.inf
    cheap_only = d.sub_k == 0
    for b in bases:
        v = memo.get(ck + b, -1.0)
        if v < 0.0:  # what base_value calls, without its call
            if b <= 2 or cheap_only:
                v = _cheap_value(b if b <= 2 else 0, cur, visited, found, d, memo, sc, b)
            else:
                v = _table_base_value(b, cur, visited, found, d, memo, sc)
        if v < best:
            best = v
    return best


# ---------------------------------------------------------------------- lookahead
@njit(**_INLINE)
def work(visited, found, d):  # pragma: no cover
    """The lookahead's work estimate at a state: the unvisited nodes of the unfound objects'
    support times the finds still to make before one table holds the unfound objects (0 once
    one does). Neither factor grows along a hunt (:func:`lookahead_plan` needs that)."""
    union = np.int64(0)
    n_unfound = 0
    for k in range(d.n_obj):
        if not (found >> k) & 1:
            union |= d.obj_support[k]
            n_unfound += 1
    x = union & ~visited
    n_open = 0
    while x:
        x &= x - 1
        n_open += 1
    return n_open * max(n_unfound - d.sub_k, 0)


@njit(**_INLINE)
def heavy(level, visited, found, d, limits):  # pragma: no cover
    """Whether a state is too large for a part of the full lookahead: its :func:`work`
    reaches ``limits[level]`` (0: never). Level 0: any refinement (one step only); level 1:
    the three-step refinement; level 2: every base's value for every candidate (only the
    bases' own moves then get them, the other candidates the cheap rules')."""
    lim = limits[level]
    return lim > 0 and work(visited, found, d) >= lim


@njit(cache=True)
def candidates(cur, visited, found, first, d, bases, prune, post, nlive, sc,
               cand):  # pragma: no cover
    """The scored candidates of a state (fills ``post``/``nlive``/``cand``; returns their
    number): the local nodes with ``p_any > 0``; with ``prune > 0`` only the ``prune`` best by
    travel cost over ``p_any``, plus every base's own move (the improvement property needs
    them) and the nearest candidate; node order."""
    n = d.n_nodes
    posterior(visited, found, d, sc.mass, post, nlive)
    keep = np.zeros(n, dtype=np.bool_)
    if prune > 0:
        for b in bases:
            keep[base_choice(b, cur, visited, found, first, post, nlive, d, sc)] = True
        keep[base_choice(1, cur, visited, found, first, post, nlive, d, sc)] = True
    pany = np.empty(n)
    p_any(post, d, pany)
    nc = 0
    score = np.empty(n)
    for a in range(n):
        if pany[a] > 0.0:
            cand[nc] = a
            score[nc] = first[a] / pany[a]
            nc += 1
    if prune > 0 and nc > prune:
        order = np.argsort(score[:nc], kind="mergesort")
        for i in range(prune):
            keep[cand[order[i]]] = True
        m = 0
        for i in range(nc):
            if keep[cand[i]]:
                cand[m] = cand[i]
                m += 1
        nc = m
    return nc


@njit(cache=True)
def _q1(cur, visited, found, first, d, memo, bases, limits, prune, keep, cand, q, lbq,
        sc):  # pragma: no cover
    """Depth-1 values ``Q1(a) = first[a] + sum_m p(m) V0(a, visited + a, found + m)`` of the
    candidates (pruned to ``prune``, 0: all); fills ``cand``/``q`` and ``lbq`` (each
    candidate's lower bound, below), returns their number.

    Branch and bound: candidates are scored in the order of a lower bound on ``Q1`` (the
    tables' :func:`bound` of each successor); one whose bound exceeds the ``keep``-th best
    ``Q1`` so far (beyond the 1e-9 tie tolerance) is not scored and gets ``inf``: it can be
    neither the arg-min nor among the ``keep`` best.
    """
    post = np.empty(len(d.pl_obj))
    nlive = np.empty(d.n_obj, dtype=np.int64)
    nc = candidates(cur, visited, found, first, d, bases, prune, post, nlive, sc, cand)
    out_p = np.empty((nc, d.max_out))
    out_m = np.empty((nc, d.max_out), dtype=np.int64)
    n_out = np.empty(nc, dtype=np.int64)
    state_codes(visited, found, d, sc)
    p_any(post, d, sc.pany)
    successor_bounds(visited, found, post, nlive, sc.pany, d, sc, 0)
    g_p, g_m, g_lb = sc.g_p, sc.g_m, sc.g_lb
    for i in range(nc):  # copied out: the base values below reuse the scratch
        a = cand[i]
        n_out[i] = sc.g_n[a]
        total = 0.0
        for r in range(n_out[i]):
            out_p[i, r] = g_p[a, r]
            out_m[i, r] = g_m[a, r]
            if g_lb[a, r] >= 0.0:
                total += g_p[a, r] * g_lb[a, r]
        lbq[i] = first[a] + total
    light = bases
    own = np.zeros(d.n_nodes, dtype=np.bool_)
    if heavy(2, visited, found, d, limits):
        # only the bases' own moves get every base's value; the others the cheap rules'
        n_cheap = 0
        for b in bases:
            if b <= 2:
                n_cheap += 1
        if 0 < n_cheap < len(bases):
            light = np.empty(n_cheap, dtype=np.int64)
            n_cheap = 0
            for b in bases:
                if b <= 2:
                    light[n_cheap] = b
                    n_cheap += 1
            for b in bases:
                own[base_choice(b, cur, visited, found, first, post, nlive, d, sc)] = True
    order = np.argsort(lbq[:nc], kind="mergesort")
    best = np.full(max(keep, 1), np.inf)  # the keep smallest Q1 so far, ascending
    for r0 in range(nc):
        i = order[r0]
        thr = best[-1]
        if lbq[i] > thr + _REL * abs(thr):
            q[i] = np.inf
            continue
        a = cand[i]
        vis = visited | (np.int64(1) << a)
        total = 0.0
        for r in range(n_out[i]):
            f = found | out_m[i, r]
            if f == d.full:
                continue
            t = exact_table(a, vis, f, d)
            if t < 0.0:
                t = min_base_value(a, vis, f, d, memo, bases if own[a] else light, sc)
            total += out_p[i, r] * t
        v = first[a] + total
        q[i] = v
        if v < best[-1]:
            j = len(best) - 1
            while j > 0 and best[j - 1] > v:
                best[j] = best[j - 1]
                j -= 1
            best[j] = v
    return nc


@njit(cache=True)
def _v1(cur, visited, found, d, memo, bases, limits, prune, sc):  # pragma: no cover
    """``V1``: the least depth-1 value at a state over the candidates pruned to ``prune``
    (0 when done, the table where exact); memoised under the tag ``N_RULES``."""
    if found == d.full:
        return 0.0
    t = exact_table(cur, visited, found, d)
    if t >= 0.0:
        return t
    key = canonical_key(cur, visited, found, d) * N_TAGS + N_RULES
    v = memo.get(key, -1.0)
    if v >= 0.0:
        return v
    cand = np.empty(d.n_nodes, dtype=np.int64)
    q = np.empty(d.n_nodes)
    nc = _q1(cur, visited, found, d.cost[cur], d, memo, bases, limits, prune, 1, cand, q,
             np.empty(d.n_nodes), sc)
    best = np.inf
    for i in range(nc):
        if q[i] < best:
            best = q[i]
    memo[key] = best
    return best


@njit(**_INLINE)
def _pruned(i, q, lbq, nc, least):  # pragma: no cover
    """Whether :func:`_refine1`/:func:`_refine2` may leave candidate ``i`` as it is: its lower
    bound ``lbq[i]`` exceeds (beyond the 1e-9 tie tolerance) the ``len(least)``-th least value
    of the *other* candidates as they stand (``least``: work array)."""
    least[:] = np.inf
    for j in range(nc):
        v = q[j]
        if j == i or v >= least[-1]:
            continue
        h = len(least) - 1
        while h > 0 and least[h - 1] > v:
            least[h] = least[h - 1]
            h -= 1
        least[h] = v
    thr = least[-1]
    return lbq[i] > thr + _REL * abs(thr)


@njit(cache=True)
def _outcome_work(visited, found, d):  # pragma: no cover
    """The state's posterior (``post``, ``nlive``) and the work arrays of :func:`outcomes`
    (``hit``, ``nhit``, and ``out_p``, ``out_m`` of one row), for the refinements of its
    candidates."""
    post = np.empty(len(d.pl_obj))
    nlive = np.empty(d.n_obj, dtype=np.int64)
    posterior(visited, found, d, np.empty(d.n_obj), post, nlive)
    return (post, nlive, np.empty(d.n_obj), np.empty(d.n_obj, dtype=np.int64),
            np.empty((1, d.max_out)), np.empty((1, d.max_out), dtype=np.int64))


@njit(cache=True)
def _q3(a, visited, found, first, d, memo, bases, limits, top, prune, post, nlive, hit, nhit,
        out_p, out_m, sc):  # pragma: no cover
    """``Q3(a) = first[a] + sum_m p(m) V2(a, visited + a, found + m)`` (:func:`_v2`, inner
    ``top``), with the state's posterior and work arrays of :func:`_outcome_work`."""
    n_out = outcomes(a, post, nlive, d, hit, nhit, out_p, out_m, 0)
    vis = visited | (np.int64(1) << a)
    total = 0.0
    for o in range(n_out):
        total += out_p[0, o] * _v2(a, vis, found | out_m[0, o], d, memo, bases, limits, top,
                                   prune, sc)
    return first[a] + total


# _refine1 and _refine2 are one step written twice (V1 / V2), on purpose: one function for
# both would be recursive (refining with V2 calls _v2 -> _q2 -> the V1 refinement), and
# numba 0.68.1 does not cache that: a toy of the same call cycle (refine -> q3 -> v2 -> q2 ->
# refine, all cache=True) compiles and runs, then segfaults when it is loaded back from the
# on-disk cache; passing the step as a function argument instead makes every caller
# uncachable ("uses dynamic globals"), i.e. table-rollout's ~5 min compile on every start.
@njit(cache=True)
def _refine1(visited, found, first, d, memo, bases, limits, prune, cand, q, lbq, nc, count, keep,
             sc):  # pragma: no cover
    """One more step for the ``count`` best candidates by ``q`` (0: none): ``q[i]`` becomes
    ``min(q[i], first[a] + sum_m p(m) V1(a, visited + a, found + m))`` (:func:`_v1`).

    Branch and bound (:func:`_pruned`): a candidate whose lower bound ``lbq[i]`` exceeds the
    ``keep``-th least value of the others as they stand is left as it is. The others' values
    only decrease, so its refined value, at least ``lbq[i]``, could not have been among the
    ``keep`` least, nor within the tie tolerance of the least: the ``keep`` best candidates,
    their order, their values and the least value are those of refining every one
    (``formulations/anytime.md``, section 7). :func:`_refine2` is the same step with ``V2``.
    """
    if count <= 0 or nc == 0:
        return
    post, nlive, hit, nhit, out_p, out_m = _outcome_work(visited, found, d)
    least = np.empty(max(keep, 1))
    order = np.argsort(q[:nc], kind="mergesort")
    for r in range(min(count, nc)):
        i = order[r]
        if q[i] == np.inf:
            break
        if _pruned(i, q, lbq, nc, least):
            continue
        a = cand[i]
        n_out = outcomes(a, post, nlive, d, hit, nhit, out_p, out_m, 0)
        vis = visited | (np.int64(1) << a)
        total = 0.0
        for o in range(n_out):
            total += out_p[0, o] * _v1(a, vis, found | out_m[0, o], d, memo, bases, limits,
                                       prune, sc)
        q[i] = min(q[i], first[a] + total)


@njit(cache=True)
def _refine2(visited, found, first, d, memo, bases, limits, top, prune, cand, q, lbq, nc, count,
             keep, sc):  # pragma: no cover
    """:func:`_refine1` with ``V2`` (:func:`_v2`, inner ``top``) instead of ``V1``."""
    if count <= 0 or nc == 0:
        return
    post, nlive, hit, nhit, out_p, out_m = _outcome_work(visited, found, d)
    least = np.empty(max(keep, 1))
    order = np.argsort(q[:nc], kind="mergesort")
    for r in range(min(count, nc)):
        i = order[r]
        if q[i] == np.inf:
            break
        if _pruned(i, q, lbq, nc, least):
            continue
        q[i] = min(q[i], _q3(cand[i], visited, found, first, d, memo, bases, limits, top, prune,
                             post, nlive, hit, nhit, out_p, out_m, sc))


@njit(cache=True)
def _q2(cur, visited, found, first, d, memo, bases, limits, top, prune, keep, cand, q, lbq,
        sc):  # pragma: no cover
    """Lookahead values of the candidates of a state; fills ``cand``/``q``/``lbq``, returns
    their number (``inf``: not scored, bound above the best).

    Every candidate gets ``Q1``; the ``top`` best of them by ``Q1`` (0: none) get
    ``Q2(a) = first[a] + sum_m p(m) V1(a, visited + a, found + m)`` instead, ``V1`` over the
    successor's candidates pruned to ``prune`` (:func:`_refine1`; the caller needs the
    ``keep`` best afterwards). ``Q2 <= Q1`` (``V1 <= V0``: the bases' moves are among the
    pruned candidates), which keeps the improvement property (``formulations/anytime.md``,
    section 7). ``first[a]`` is the travel cost from the robot (which may stand off the local
    numbering under ``walk``; ``cur`` is then any local node: it only ranks the sub-hunts of
    ``table-greedy``).
    """
    if heavy(0, visited, found, d, limits):
        top = 0
    # _q1's pruning must keep the top best exact for _refine1, and the keep best for the caller
    nc = _q1(cur, visited, found, first, d, memo, bases, limits, 0, max(top, keep, 1), cand, q,
             lbq, sc)
    _refine1(visited, found, first, d, memo, bases, limits, prune, cand, q, lbq, nc, top, keep, sc)
    return nc


@njit(cache=True)
def _v2(cur, visited, found, d, memo, bases, limits, top, prune, sc):  # pragma: no cover
    """``V2``: the least value of :func:`_q2` at a state (memoised under ``N_RULES + 1``)."""
    if found == d.full:
        return 0.0
    t = exact_table(cur, visited, found, d)
    if t >= 0.0:
        return t
    key = canonical_key(cur, visited, found, d) * N_TAGS + N_RULES + 1
    v = memo.get(key, -1.0)
    if v >= 0.0:
        return v
    cand = np.empty(d.n_nodes, dtype=np.int64)
    q = np.empty(d.n_nodes)
    nc = _q2(cur, visited, found, d.cost[cur], d, memo, bases, limits, top, prune, 1, cand, q,
             np.empty(d.n_nodes), sc)
    best = np.inf
    for i in range(nc):
        if q[i] < best:
            best = q[i]
    memo[key] = best
    return best


@njit(cache=True)
def _extend3(visited, found, first, d, memo, bases, limits, top, prune, cand, q, nc, done,
             extra, close, sc):  # pragma: no cover
    """Close calls at the decision itself: after :func:`_refine2`, up to ``extra`` more
    candidates get ``Q3``, one at a time, the least-valued one not yet refined first (node
    order on ties), as long as its value is within ``close`` (relative) of the least value.
    ``done`` marks the candidates already refined (updated). A function of the state's values
    (deterministic); values only decrease, so the improvement property stays
    (``formulations/anytime.md``, section 7). Returns how many were refined."""
    if extra <= 0 or nc == 0:
        return 0
    post, nlive, hit, nhit, out_p, out_m = _outcome_work(visited, found, d)
    n_ext = 0
    while n_ext < extra:
        best = np.inf
        j = -1
        for i in range(nc):
            if q[i] < best:
                best = q[i]
            if not done[i] and q[i] < np.inf and (j < 0 or q[i] < q[j]):
                j = i
        if j < 0 or q[j] > best * (1.0 + close):
            break
        done[j] = True
        n_ext += 1
        q[j] = min(q[j], _q3(cand[j], visited, found, first, d, memo, bases, limits, top, prune,
                             post, nlive, hit, nhit, out_p, out_m, sc))
    return n_ext


@njit(cache=True)
def q_values(cur, visited, found, first, d, memo, bases, limits, top, prune, top3, far3, extra3,
             close3, cand, q, sc):  # pragma: no cover
    """Lookahead values of the candidates of a state; fills ``cand``/``q``, returns their
    number (``inf``: not scored, its bound is above the best).

    :func:`_q2` (``Q1`` for all, ``Q2`` for the ``top`` best), then for the ``top3`` best of
    those (0: none) ``Q3(a) = first[a] + sum_m p(m) V2(a, visited + a, found + m)`` -- the best
    always, the others only if their value is within ``far3`` (relative; 0: no such test) of
    the best one's, both before refining -- then for up to ``extra3`` more whose values are
    within ``close3`` of the least (:func:`_extend3`). Both tests read only values of the
    state, so the decision stays a function of the state.
    ``Q3 <= Q2 <= Q1`` and each level's arg-min is among the next level's scored ones, which
    keeps the improvement property (``formulations/anytime.md``, section 7). A candidate the
    branch and bound of :func:`_refine2` leaves unrefined keeps its last value, above the
    least: the arg-min and the least value are those without pruning.
    """
    lbq = np.empty(d.n_nodes)
    if heavy(1, visited, found, d, limits):
        top3 = 0
    # the pruning of _q2 keeps the values of the top3 + extra3 best exact: the close calls of
    # _extend3 only ever pick among them (at least that many lie below any candidate beyond)
    keep = max(top3, 1) + (extra3 if top3 > 0 else 0)
    nc = _q2(cur, visited, found, first, d, memo, bases, limits, max(top, top3), prune, keep,
             cand, q, lbq, sc)
    if top3 <= 0:
        return nc
    order = np.argsort(q[:nc], kind="mergesort")
    count = min(top3, nc)
    if far3 > 0.0:
        lead = q[order[0]]
        count = 1
        while count < min(top3, nc) and q[order[count]] <= lead * (1.0 + far3):
            count += 1
    _refine2(visited, found, first, d, memo, bases, limits, top, prune, cand, q, lbq, nc, count, 1,
             sc)
    if extra3 > 0:
        done = np.zeros(nc, dtype=np.bool_)
        for r in range(count):
            done[order[r]] = True
        _extend3(visited, found, first, d, memo, bases, limits, top, prune, cand, q, nc, done,
                 extra3, close3, sc)
    return nc


@njit(cache=True)
def base_move(rule, cur, visited, found, first, d, sc):  # pragma: no cover
    """The move of the table-completed base ``rule`` at a state (a local node).

    The rule's move while no table holds the unfound objects; once one does, the tables'
    optimal move (least ``first[a] + sum_m p(m) V*(a, m)``; ties as in the rules).
    """
    post = np.empty(len(d.pl_obj))
    nlive = np.empty(d.n_obj, dtype=np.int64)
    posterior(visited, found, d, np.empty(d.n_obj), post, nlive)
    if exact_table(max(cur, 0), visited, found, d) < 0.0:
        return base_choice(rule, max(cur, 0), visited, found, first, post, nlive, d, sc)
    pany = np.empty(d.n_nodes)
    p_any(post, d, pany)
    hit = np.empty(d.n_obj)
    nhit = np.empty(d.n_obj, dtype=np.int64)
    out_p = np.empty((1, d.max_out))
    out_m = np.empty((1, d.max_out), dtype=np.int64)
    best = -1
    bs = np.inf
    bc = np.inf
    for a in range(d.n_nodes):
        if pany[a] <= 0.0:
            continue
        n_out = outcomes(a, post, nlive, d, hit, nhit, out_p, out_m, 0)
        vis = visited | (np.int64(1) << a)
        tot = 0.0
        for i in range(n_out):
            f = found | out_m[0, i]
            if f != d.full:
                tot += out_p[0, i] * exact_table(a, vis, f, d)
        c = first[a]
        score = c + tot
        if (best < 0 or score < bs - _REL * abs(bs)
                or (score <= bs + _REL * abs(bs) and c < bc)):
            best = a
            bs = score
            bc = c
    return best
