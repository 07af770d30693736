"""Subset tables: the exact optimum of every sub-hunt on ``k`` objects, as an admissible bound.

For a set ``A`` of objects, the *sub-hunt* on ``A`` is the hunt that must find only the
objects of ``A`` (same map, same priors). Its optimal expected remaining cost
:math:`V^*_A(c, V, F)` is a lower bound on the full hunt's :math:`V^*(c, V, F)`: any policy of
the full hunt, watched only through what it learns about ``A``, is a randomised policy of the
sub-hunt (the other objects are independent of ``A``, so their outcomes are independent
coins), and it has found every object of ``A`` no later than every object. When every unfound
object is in ``A`` the two are equal: the table gives the exact value (proof in
``formulations/optimal.md``, "Subset tables").

:func:`build_tables` computes :math:`V^*_A` for every ``k``-subset ``A`` of the eligible
objects (at most :data:`MAX_SUPPORT` support nodes each) by backward induction over the digit
states: an object's digit is the set of its support nodes observed (a bit pattern), or
``2**s`` once it is found; every move raises some digit, so the states are processed from the
highest mixed-radix index down. ``k`` is the largest size whose tables fit in
``max_entries`` floats. :func:`table_bound` reads them in the search: the exact value if the
unfound objects fit in one table, else the best table over the unfound objects.
"""

from __future__ import annotations

import itertools
import math
import time
from typing import NamedTuple

import numpy as np
from numba import njit, prange

__all__ = ["SubsetTables", "plan_subsets", "build_tables", "table_bound", "MAX_SUPPORT",
           "MAX_OBJECTS", "DEFAULT_MAX_ENTRIES", "digit_radix"]

#: Objects with more support nodes than this are not tabled.
MAX_SUPPORT = 8
#: Instances with more objects than this get no tables (the dense subset lookup is 2**K).
MAX_OBJECTS = 20
#: Default budget of the tables (float64 entries): 4 GiB (the solver caps it at half its
#: memory limit: 2 GiB under its default limit of 4 GiB).
DEFAULT_MAX_ENTRIES = 1 << 29
#: Construction speed assumed when a time limit caps the tables: table entries times
#: candidate moves per second (measured 7e7 on a loaded 2-core machine; taken at 4e7).
BUILD_RATE = 4e7
#: The same for the compact layout: table entries times twice the mean slots per digit state
#: per second (measured 6.1e7 per CPU second on 10 x 3, k = 6: 8.9e9 in 146 CPU s on two
#: threads; taken at 5e7 for the wall clock).
BUILD_RATE_COMPACT = 5e7
#: The ``auto`` layout is compact (for a larger ``k``) only if the dense tables would leave at
#: least this many objects to the search. Measured: 8 x 3 (dense k = 5 leaves 3) is certified
#: faster with dense k = 5 than compact k = 6 (6.6 s of build CPU against about 3 s of
#: search; same-run previous release 6.6 s wall, compact 12.2 s); 10 x 3 (dense k = 5 leaves
#: 5) ends 600 s at 14% with dense k = 5 and at 6.6-6.9% with compact k = 6.
COMPACT_MIN_UNTABLED = 4
#: Under a time limit, the construction time of plans of at least this many subsets is
#: projected from the measured time of their first subset (and ``k`` lowered if it does not
#: fit).
CALIBRATE_MIN_SUBSETS = 8
#: Tables of at least this many entries are filled on every core (subsets in parallel).
PARALLEL_MIN_ENTRIES = 1 << 22


class CompactLayout(NamedTuple):
    """The *compact* layout of the tables (objects with pairwise disjoint supports).

    Instead of :math:`V_A(c, D)` for every robot node ``c`` (``L`` floats per digit state
    ``D``), a compact table stores, per ``D``, one *slot* per unobserved support node ``m`` of
    each unfound member: :math:`E_m(D) = \\sum_S P(S \\mid m) V_A(m, D'_S)`, the expected
    value after moving to ``m`` (``inf`` if ``m`` is in no live placement). Then
    :math:`V_A(c, D) = \\min_m e_{cm} + E_m(D)` is read in the search. Only the node's owner
    changes at ``m`` (supports are disjoint), so the slots of a ``D`` are its members'
    unobserved nodes in member order: about 9 per ``D`` for 6 objects x 3 single-node
    placements instead of ``L = 31``. The start of ``D``'s slots is a closed-form prefix
    count (:func:`_compact_base`).

    Attributes
    ----------
    on : int
        1 if ``values`` is in this layout.
    unobs : numpy.ndarray
        ``(K, R, w)`` the unobserved support nodes (solver numbering) of each object's digit.
    nunobs : numpy.ndarray
        ``(K, R)`` their number (0 for the found digit).
    cum : numpy.ndarray
        ``(K, R + 1)`` prefix sums of ``nunobs`` over the digits.
    ctot : numpy.ndarray
        ``(K,)`` the total of ``nunobs`` over an object's digits.
    """

    on: int
    unobs: np.ndarray
    nunobs: np.ndarray
    cum: np.ndarray
    ctot: np.ndarray


class SubsetTables:
    """The tables of one instance (solver numbering) and their lookup arrays.

    Attributes
    ----------
    k : int
        Size of the tabled subsets (0: no tables).
    masks : numpy.ndarray
        ``int64`` object mask of each tabled subset.
    offset, stride : numpy.ndarray
        Start of each subset's table in ``values``; ``(n_sub, K)`` digit strides (0 for
        objects outside the subset), in units of ``L`` entries (the robot's node is the lowest
        digit).
    lookup : numpy.ndarray
        ``int64`` per object mask (``2**K``): a tabled subset containing it, or -1.
    values : numpy.ndarray
        The optimal values.
    obj_nodes, obj_ns : numpy.ndarray
        Each object's support nodes (padded with -1) and their number.
    pat2dig, dig2pat, radix : numpy.ndarray
        An object's digit: the rank of its observed pattern among the *possible* ones (those
        leaving a placement alive), ``radix - 1`` once found; ``pat2dig`` is -1 for an
        impossible pattern.
    members : numpy.ndarray
        ``(n_sub, k)`` the objects of each tabled subset.
    compact : CompactLayout
        The slot layout of ``values`` when ``compact.on`` (see :class:`CompactLayout`).
    """

    def __init__(self, k, masks, offset, stride, lookup, values, obj_nodes, obj_ns, pat2dig,
                 dig2pat, radix, members=None, compact=None):
        self.k = k
        self.members = (np.zeros((len(masks), max(k, 1)), dtype=np.int64) if members is None
                        else members)
        n_obj = len(radix)
        self.compact = compact if compact is not None else CompactLayout(
            0, np.zeros((n_obj, 1, 1), dtype=np.int64), np.zeros((n_obj, 1), dtype=np.int64),
            np.zeros((n_obj, 2), dtype=np.int64), np.zeros(n_obj, dtype=np.int64))
        self.masks, self.offset, self.stride = masks, offset, stride
        self.lookup, self.values = lookup, values
        self.obj_nodes, self.obj_ns = obj_nodes, obj_ns
        self.pat2dig, self.dig2pat, self.radix = pat2dig, dig2pat, radix

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.masks, self.offset, self.stride, self.lookup,
                                      self.values, self.obj_nodes, self.obj_ns, self.pat2dig,
                                      self.dig2pat, self.radix, self.members))\
            + sum(a.nbytes for a in self.compact[1:])

    def fields(self) -> dict[str, object]:
        """The ``sub_*`` fields of :class:`~sh_opt.exact._problem.ProblemData`."""
        return dict(sub_k=self.k, sub_masks=self.masks, sub_offset=self.offset,
                    sub_stride=self.stride, sub_lookup=self.lookup, sub_values=self.values,
                    sub_obj_nodes=self.obj_nodes, sub_obj_ns=self.obj_ns,
                    sub_pat2dig=self.pat2dig, sub_radix=self.radix,
                    sub_members=self.members, sub_compact=self.compact.on,
                    sub_unobs=self.compact.unobs, sub_nunobs=self.compact.nunobs,
                    sub_cum=self.compact.cum, sub_ctot=self.compact.ctot)

    @classmethod
    def empty(cls, n_obj: int) -> SubsetTables:
        z = np.zeros(0, dtype=np.int64)
        k1 = max(n_obj, 1)
        return cls(0, z, z, np.zeros((0, k1), dtype=np.int64), np.full(1, -1, dtype=np.int64),
                   np.zeros(0), np.full((k1, 1), -1, dtype=np.int64),
                   np.zeros(k1, dtype=np.int64), np.full((k1, 1), -1, dtype=np.int64),
                   np.zeros((k1, 1), dtype=np.int64), np.ones(k1, dtype=np.int64))


def digit_radix(obj_nodes: list[int], placements: list[int]) -> list[int]:
    """The possible observed patterns of one object (bits over its sorted support nodes):
    those that leave at least one placement (node mask ``placements``) unobserved."""
    out = []
    for p in range(1 << len(obj_nodes)):
        seen = sum(1 << obj_nodes[i] for i in range(len(obj_nodes)) if p >> i & 1)
        if any(not (m & seen) for m in placements):
            out.append(p)
    return out


def plan_subsets(radix: list[int], eligible: list[int], n_nodes: int, max_entries: int,
                 max_k: int | None = None, max_seconds: float | None = None,
                 n_moves: list[int] | None = None,
                 slots: list[int] | None = None) -> tuple[int, list[tuple[int, ...]]]:
    """The largest ``k`` whose ``k``-subsets of the eligible objects fit in ``max_entries``.

    ``radix[o]`` is the number of digit values of object ``o`` (possible patterns + found).
    Returns ``(k, subsets)``; ``(0, [])`` if not even pairs fit (single objects are the
    one-object case of the solver, not tabled), or if there are more than
    :data:`MAX_OBJECTS` objects. With ``max_seconds``, also the estimated construction time
    (entries times the subset's support nodes ``n_moves``, at :data:`BUILD_RATE`) must fit.
    With ``slots`` (each object's slot total, :class:`CompactLayout`), the sizes are those
    of the compact layout and its work is entries times twice the mean slots per digit
    state, at :data:`BUILD_RATE_COMPACT`.
    """
    if len(radix) > MAX_OBJECTS:
        return 0, []
    top = len(eligible) if max_k is None else min(max_k, len(eligible))
    for k in range(top, 1, -1):
        subs = list(itertools.combinations(eligible, k))
        if len(subs) > max_entries:
            continue
        if slots is None:
            sizes = [n_nodes * math.prod(radix[o] for o in s) for s in subs]
        else:
            sizes = [compact_size([radix[o] for o in s], [slots[o] for o in s]) for s in subs]
        if sum(sizes) > max_entries:
            continue
        if max_seconds is not None:
            if slots is None:
                moves = n_moves or [1] * len(radix)
                work = sum(z * sum(moves[o] for o in s)
                           for z, s in zip(sizes, subs, strict=True))
                rate = BUILD_RATE
            else:
                work = sum(2 * z * z / math.prod(radix[o] for o in s)
                           for z, s in zip(sizes, subs, strict=True))
                rate = BUILD_RATE_COMPACT
            if work > rate * max_seconds:
                continue
        return k, subs
    return 0, []


def compact_size(radix: list[int], slots: list[int]) -> int:
    """Entries of a compact table: the slots of every digit state,
    :math:`\\sum_r C_r \\prod_{r' \\ne r} R_{r'}` (``slots[r]`` = :math:`C_r`, the slots of
    member ``r`` summed over its digits)."""
    total = math.prod(radix)
    return sum(c * (total // r) for r, c in zip(radix, slots, strict=True))


def build_tables(prob_data, obj_nodes_list: list[list[int]], max_entries: int,
                 max_k: int | None = None, max_seconds: float | None = None,
                 layout: str = "auto") -> SubsetTables:
    """Compute the subset tables of an instance (``prob_data`` a
    :class:`~sh_opt.exact._problem.ProblemData`; its ``sub_*`` fields are not read).

    ``layout``: ``"dense"`` (:math:`V_A(c, D)` for every node), ``"compact"``
    (:class:`CompactLayout`; needs the eligible objects' supports pairwise disjoint, else
    ``ValueError``) or ``"auto"`` (compact where possible, where it fits a larger ``k``
    than dense and the dense ``k`` leaves :data:`COMPACT_MIN_UNTABLED` objects untabled).

    ``max_seconds`` (wall time) caps the planned construction (:func:`plan_subsets`, then the
    calibration on the first subset) and is also a hard stop: no chunk of subsets starts
    after it (:func:`_fill_until`); the subsets filled by then are the tables (each tabled
    subset is a bound on its own, and the exact lookup only names filled ones).
    """
    n_obj, n = prob_data.n_obj, prob_data.n_nodes
    obj_ns = [len(x) for x in obj_nodes_list]
    if layout not in ("auto", "dense", "compact"):
        raise ValueError(f"table layout {layout!r} not understood; expected 'auto', 'dense' "
                         "or 'compact'")
    if n_obj > MAX_OBJECTS or max_entries < 1:
        return SubsetTables.empty(n_obj)
    eligible = [o for o in range(n_obj) if 0 < obj_ns[o] <= MAX_SUPPORT]
    disjoint = all(not set(obj_nodes_list[a]) & set(obj_nodes_list[b])
                   for a, b in itertools.combinations(eligible, 2))
    if layout == "compact" and not disjoint:
        raise ValueError("the compact table layout needs the tabled objects' supports to be "
                         "pairwise disjoint")
    compact = layout != "dense" and disjoint
    pats: list[list[int]] = [[] for _ in range(n_obj)]
    for o in eligible:
        first, count = int(prob_data.obj_first[o]), int(prob_data.obj_count[o])
        pats[o] = digit_radix(obj_nodes_list[o],
                              [int(m) for m in prob_data.pl_mask[first:first + count]])
    radix = [len(p) + 1 for p in pats]
    width = max(1, max(obj_ns))
    unobs = np.full((n_obj, max(radix), width), -1, dtype=np.int64)
    nunobs = np.zeros((n_obj, max(radix)), dtype=np.int64)
    for o in eligible:
        for d, p in enumerate(pats[o]):
            free = [v for i, v in enumerate(obj_nodes_list[o]) if not p >> i & 1]
            unobs[o, d, :len(free)] = free
            nunobs[o, d] = len(free)
    # what a move to the i-th unobserved node of object o at digit d shows: the posterior
    # mass there (hit), whether certainly (sure), the digit if not seen (dseen); hit < 0: the
    # node is in no live placement (not a candidate)
    hit = np.zeros((n_obj, max(radix), width))
    sure = np.zeros((n_obj, max(radix), width), dtype=np.int64)
    dseen = np.full((n_obj, max(radix), width), -1, dtype=np.int64)
    for o in eligible:
        first, count = int(prob_data.obj_first[o]), int(prob_data.obj_count[o])
        masks_o = [int(m) for m in prob_data.pl_mask[first:first + count]]
        prior = [float(p) for p in prob_data.pl_prob[first:first + count]]
        index = {p: d for d, p in enumerate(pats[o])}
        for d, p in enumerate(pats[o]):
            seen = sum(1 << v for i, v in enumerate(obj_nodes_list[o]) if p >> i & 1)
            live = [j for j, m in enumerate(masks_o) if not m & seen]
            tot = sum(prior[j] for j in live)
            post = {j: prior[j] / tot for j in live}  # (as the search: normalised, summed)
            for i in range(nunobs[o, d]):
                v = int(unobs[o, d, i])
                at = [j for j in live if masks_o[j] >> v & 1]
                if not at:
                    hit[o, d, i] = -1.0
                    continue
                h = 0.0
                for j in at:
                    h += post[j]
                hit[o, d, i] = h
                sure[o, d, i] = int(len(at) == len(live) or h >= 1.0)
                if not sure[o, d, i]:
                    bit = obj_nodes_list[o].index(v)
                    dseen[o, d, i] = index[p | (1 << bit)]
    cum = np.zeros((n_obj, max(radix) + 1), dtype=np.int64)
    cum[:, 1:] = np.cumsum(nunobs, axis=1)
    ctot = nunobs.sum(axis=1)
    t_start = time.perf_counter()
    may_compact = compact
    while True:
        left = None if max_seconds is None else max_seconds - (time.perf_counter() - t_start)
        if may_compact and layout == "auto":
            # compact only where it tables larger subsets and the dense ones would leave a
            # large search: its reads cost more (10 x 3, k = 5: 80 us per table_bound
            # instead of 36 us dense) and its larger k costs build time (see
            # COMPACT_MIN_UNTABLED)
            k_dense, _ = plan_subsets(radix, eligible, n, max_entries, max_k, left, obj_ns)
            k_compact, _ = plan_subsets(radix, eligible, n, max_entries, max_k, left, obj_ns,
                                        slots=ctot.tolist())
            compact = (k_compact > k_dense
                       and len(eligible) - k_dense >= COMPACT_MIN_UNTABLED)
        k, subs = plan_subsets(radix, eligible, n, max_entries, max_k, left, obj_ns,
                               slots=ctot.tolist() if compact else None)
        if k == 0:
            return SubsetTables.empty(n_obj)
        obj_nodes = np.full((n_obj, width), -1, dtype=np.int64)
        pat2dig = np.full((n_obj, 1 << width), -1, dtype=np.int64)
        dig2pat = np.full((n_obj, max(radix)), -1, dtype=np.int64)
        for o, nodes in enumerate(obj_nodes_list):
            obj_nodes[o, :len(nodes)] = nodes
            for d, p in enumerate(pats[o]):
                pat2dig[o, p] = d
                dig2pat[o, d] = p
        ns = np.array(obj_ns, dtype=np.int64)
        rad = np.array(radix, dtype=np.int64)
        masks = np.array([sum(1 << o for o in s) for s in subs], dtype=np.int64)
        members = np.array(subs, dtype=np.int64)
        stride = np.zeros((len(subs), n_obj), dtype=np.int64)
        sizes = np.zeros(len(subs), dtype=np.int64)
        for i, s in enumerate(subs):
            st = 1
            for o in s:
                stride[i, o] = st
                st *= radix[o]
            sizes[i] = st
        layout_arrays = CompactLayout(int(compact), unobs, nunobs, cum, ctot)
        if compact:
            entries = np.array([compact_size([radix[o] for o in s], [int(ctot[o]) for o in s])
                                for s in subs], dtype=np.int64)
        else:
            entries = sizes * n
        offset = np.concatenate([[0], np.cumsum(entries)[:-1]]).astype(np.int64)
        values = np.zeros(int(entries.sum()))

        if compact:
            rest = (rad, unobs, nunobs, cum, ctot, hit, sure, dseen, prob_data.cost)
        else:
            rest = (obj_nodes, ns, pat2dig, dig2pat, rad, prob_data.cost, prob_data.pl_obj,
                    prob_data.pl_prob, prob_data.pl_mask, prob_data.obj_first,
                    prob_data.obj_count, n)
        tabs = (values, members, stride, sizes, offset)

        # both cores where they pay: threads cost more than they give on small tables
        parallel = len(values) >= PARALLEL_MIN_ENTRIES and len(subs) > 1
        stop_at = None if max_seconds is None else t_start + max_seconds
        if max_seconds is None or len(subs) < CALIBRATE_MIN_SUBSETS:
            n_done = _fill_until(tabs, rest, 0, len(subs), parallel, compact, stop_at)
            break
        # calibrate on the machine as loaded now: time the first subset (on one thread); if
        # the rest would not fit the time on one thread, take the next smaller k. The kernels
        # are compiled first by calls on an empty range of subsets (same types, no work):
        # numba compiles on the first call (or on a stale cache, e.g. after an upgrade), and a
        # compile counted in the timed subset made a fresh install plan k = 5 instead of 6 on
        # 10 x 3 hunts (measured: 14% gap at 600 s instead of certified in ~120 s).
        _fill_range(tabs, rest, 0, 0, False, compact)
        if parallel:
            _fill_range(tabs, rest, 0, 0, True, compact)
        t1 = time.perf_counter()
        _fill_range(tabs, rest, 0, 1, False, compact)
        projected = (time.perf_counter() - t1) * (len(subs) - 1)
        if projected <= max_seconds - (time.perf_counter() - t_start):
            n_done = _fill_until(tabs, rest, 1, len(subs), parallel, compact, stop_at)
            break
        max_k = k - 1
        del values, tabs
    if n_done == 0:
        return SubsetTables.empty(n_obj)
    if n_done < len(subs):  # out of time: the filled subsets are the tables (each is a bound)
        masks, members, stride = masks[:n_done], members[:n_done], stride[:n_done]
        offset = offset[:n_done]
        values = values[:int(offset[-1] + entries[n_done - 1])].copy()
    lookup = np.full(1 << n_obj, -1, dtype=np.int64)
    _fill_lookup(lookup, masks)
    return SubsetTables(k, masks, offset, stride, lookup, values, obj_nodes, ns, pat2dig,
                        dig2pat, rad, members, layout_arrays)


def _fill_until(tabs: tuple, rest: tuple, lo: int, hi: int, parallel: bool, compact: bool,
                stop_at: float | None) -> int:
    """Fill the tables of subsets ``lo..hi-1`` in chunks, none started after ``stop_at``
    (a :func:`time.perf_counter` value; ``None``: all at once); return the index after the
    last filled subset (``hi`` if all).

    Each chunk is sized from the measured time per subset to take at most half the time
    left (and at most twice the previous chunk), so the fill ends at most about one chunk
    after ``stop_at`` even if the machine slows down meanwhile.
    """
    if stop_at is None:
        _fill_range(tabs, rest, lo, hi, parallel, compact)
        return hi
    i, chunk = lo, 2 if parallel else 1
    now = time.perf_counter()  # (one clock reading per chunk)
    while i < hi and now < stop_at:
        j = min(hi, i + chunk)
        _fill_range(tabs, rest, i, j, parallel and j - i > 1, compact)
        t, now = now, time.perf_counter()
        per = (now - t) / (j - i)
        i = j
        chunk = max(1, min(2 * chunk, int(0.5 * (stop_at - now) / max(per, 1e-9))))
    return i


def _fill_range(tabs: tuple, rest: tuple, lo: int, hi: int, parallel: bool,
                compact: bool) -> None:
    """Fill the tables of subsets ``lo..hi-1`` (``tabs``: values and the per-subset arrays;
    ``rest``: the layout's other arguments)."""
    values, members, stride, sizes, offset = tabs
    sl = slice(lo, hi)
    if compact:
        f = _fill_compact if parallel else _fill_compact_serial
    else:
        f = _fill if parallel else _fill_serial
    f(values, members[sl], stride[sl], sizes[sl], offset[sl], *rest)


@njit(cache=True)
def _compact_base(members, stride_s, radix, nunobs, cum, ctot, dig):  # pragma: no cover
    """Index of the first slot of the digit state ``dig`` (digits by member position) in its
    compact table: the slots of every smaller code, counted by the highest differing digit
    ``j`` (digits above equal, digit ``j`` smaller, digits below free):
    :math:`\\sum_j W_j (d_j\\,\\mathrm{above}_j + \\mathrm{cum}_j(d_j)) + d_j B_j`, with
    :math:`W_j` the stride, :math:`\\mathrm{above}_j = \\sum_{r>j} n_r(d_r)` and
    :math:`B_j = \\sum_{r<j} C_r W_j / R_r` (:math:`B_{j+1} = R_j B_j + C_j W_j`)."""
    k = len(members)
    above = np.int64(0)
    for r in range(k):
        above += nunobs[members[r], dig[r]]
    total = np.int64(0)
    below = np.int64(0)
    for j in range(k):
        oj = members[j]
        w = stride_s[oj]
        above -= nunobs[oj, dig[j]]
        total += dig[j] * (above * w + below) + cum[oj, dig[j]] * w
        below = radix[oj] * below + ctot[oj] * w
    return total


@njit(cache=True)
def _compact_min(values, start, members, unobs, nunobs, dig, c, cost):  # pragma: no cover
    """:math:`V_A(c, D) = \\min_m e_{cm} + E_m(D)` from the slots at ``start`` (0 once every
    member is found)."""
    best = np.inf
    slot = start
    any_slot = False
    for r in range(len(members)):
        o = members[r]
        d = dig[r]
        for i in range(nunobs[o, d]):
            any_slot = True
            v = cost[c, unobs[o, d, i]] + values[slot]
            slot += 1
            if v < best:
                best = v
    return best if any_slot else 0.0


@njit(cache=True, parallel=True)
def _fill_compact(values, members, stride, sizes, offset, radix, unobs, nunobs, cum, ctot, hit,
                  sure, dseen, cost):  # pragma: no cover
    """Backward induction of every compact table, the subsets in parallel."""
    for s in prange(len(members)):
        _fill_compact_one(s, values, members, stride, sizes, offset, radix, unobs, nunobs, cum,
                          ctot, hit, sure, dseen, cost)


@njit(cache=True)
def _fill_compact_serial(values, members, stride, sizes, offset, radix, unobs, nunobs, cum,
                         ctot, hit, sure, dseen, cost):  # pragma: no cover
    """:func:`_fill_compact` on one thread."""
    for s in range(len(members)):
        _fill_compact_one(s, values, members, stride, sizes, offset, radix, unobs, nunobs, cum,
                          ctot, hit, sure, dseen, cost)


@njit(cache=True)
def _fill_compact_one(s, values, members, stride, sizes, offset, radix, unobs, nunobs, cum,
                      ctot, hit, sure, dseen, cost):  # pragma: no cover
    """Backward induction of the compact table of subset ``s`` (every digit state, highest
    code first). A move to ``m`` changes only the digit of ``m``'s owner, to "found" with the
    probability ``hit`` of its live placements at ``m``, else to ``dseen`` (``m`` observed);
    the start of that state's slots differs from this one's by a closed form (see
    :func:`_compact_base`)."""
    mem = members[s]
    k = len(mem)
    digit = np.zeros(k, dtype=np.int64)
    above = np.zeros(k, dtype=np.int64)
    bel = np.zeros(k, dtype=np.int64)
    base_s = offset[s]
    st_s = stride[s]
    for code in range(sizes[s] - 1, -1, -1):
        x = code
        for r in range(k):
            o = mem[r]
            digit[r] = x % radix[o]
            x //= radix[o]
        start = base_s + _compact_base(mem, st_s, radix, nunobs, cum, ctot, digit)
        slot = start
        # above[r]: slots of the digits above r; bel[r]: B_r of _compact_base
        tot_n = np.int64(0)
        for r in range(k):
            tot_n += nunobs[mem[r], digit[r]]
        below = np.int64(0)
        for r in range(k):
            o = mem[r]
            tot_n -= nunobs[o, digit[r]]
            above[r] = tot_n
            bel[r] = below
            below = radix[o] * below + ctot[o] * st_s[o]
        for r in range(k):
            o = mem[r]
            d = digit[r]
            w = st_s[o]
            low = code % w
            for i in range(nunobs[o, d]):
                h = hit[o, d, i]
                if h < 0.0:  # in no live placement: not a candidate
                    values[slot] = np.inf
                    slot += 1
                    continue
                m = unobs[o, d, i]
                d2 = radix[o] - 1  # found here
                digit[r] = d2
                e = _compact_min(values, start + (d2 - d) * (above[r] * w + bel[r])
                                 + (cum[o, d2] - cum[o, d]) * w
                                 + (nunobs[o, d2] - nunobs[o, d]) * low,
                                 mem, unobs, nunobs, digit, m, cost)
                if not sure[o, d, i]:  # not seen: the pattern gains m
                    d2 = dseen[o, d, i]
                    digit[r] = d2
                    e = h * e + (1.0 - h) * _compact_min(
                        values, start + (d2 - d) * (above[r] * w + bel[r])
                        + (cum[o, d2] - cum[o, d]) * w + (nunobs[o, d2] - nunobs[o, d]) * low,
                        mem, unobs, nunobs, digit, m, cost)
                digit[r] = d
                values[slot] = e
                slot += 1


@njit(cache=True)
def _fill_lookup(lookup, masks):  # pragma: no cover
    for i in range(len(masks)):
        m = masks[i]
        sub = m
        while True:  # every submask of m
            if lookup[sub] < 0:
                lookup[sub] = i
            if sub == 0:
                break
            sub = (sub - 1) & m


@njit(cache=True, parallel=True)
def _fill(values, members, stride, sizes, offset, obj_nodes, ns, pat2dig, dig2pat, radix,
          cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count, n):  # pragma: no cover
    """Backward induction of every subset table (see the module docstring), the subsets in
    parallel (each table only reads itself)."""
    for s in prange(len(members)):
        _fill_one(s, values, members, stride, sizes, offset, obj_nodes, ns, pat2dig, dig2pat,
                  radix, cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count, n)


@njit(cache=True)
def _fill_serial(values, members, stride, sizes, offset, obj_nodes, ns, pat2dig, dig2pat,
                 radix, cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count,
                 n):  # pragma: no cover
    """:func:`_fill` on one thread."""
    for s in range(len(members)):
        _fill_one(s, values, members, stride, sizes, offset, obj_nodes, ns, pat2dig, dig2pat,
                  radix, cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count, n)


@njit(cache=True)
def _fill_one(s, values, members, stride, sizes, offset, obj_nodes, ns, pat2dig, dig2pat,
              radix, cost, pl_obj, pl_prob, pl_mask, obj_first, obj_count,
              n):  # pragma: no cover
    """Backward induction of the table of subset ``s``: every digit state, highest first."""
    k = members.shape[1]
    n_pl = len(pl_obj)
    digit = np.zeros(k, dtype=np.int64)
    pattern = np.zeros(k, dtype=np.int64)
    post = np.zeros(n_pl)
    nlive = np.zeros(k, dtype=np.int64)
    out_p = np.zeros(1 << k)
    out_d = np.zeros(1 << k, dtype=np.int64)
    e_m = np.full(n, np.inf)
    cands = np.zeros(n, dtype=np.int64)
    base = offset[s]
    for code in range(sizes[s] - 1, -1, -1):
        x = code
        all_found = True
        for r in range(k):
            o = members[s, r]
            digit[r] = x % radix[o]
            x //= radix[o]
            if digit[r] < radix[o] - 1:
                all_found = False
                pattern[r] = dig2pat[o, digit[r]]
            else:
                pattern[r] = -1
        row = base + code * n
        if all_found:
            for c in range(n):
                values[row + c] = 0.0
            continue
        # posteriors of the unfound members (a possible pattern leaves mass)
        cand = np.int64(0)
        for r in range(k):
            o = members[s, r]
            nlive[r] = 0
            if pattern[r] < 0:
                continue
            vm = np.int64(0)
            for i in range(ns[o]):
                if (pattern[r] >> i) & 1:
                    vm |= np.int64(1) << obj_nodes[o, i]
            tot = 0.0
            for j in range(obj_first[o], obj_first[o] + obj_count[o]):
                if pl_mask[j] & vm:
                    post[j] = 0.0
                else:
                    post[j] = pl_prob[j]
                    tot += pl_prob[j]
            for j in range(obj_first[o], obj_first[o] + obj_count[o]):
                if post[j] > 0.0:
                    post[j] /= tot
                    cand |= pl_mask[j]
                    nlive[r] += 1
        for m in range(n):
            e_m[m] = np.inf
            if not (cand >> m) & 1:
                continue
            n_out = 1
            out_p[0] = 1.0
            out_d[0] = code
            for r in range(k):
                o = members[s, r]
                if pattern[r] < 0:
                    continue
                bit = -1
                for i in range(ns[o]):
                    if obj_nodes[o, i] == m:
                        bit = i
                if bit < 0:
                    continue
                hit = 0.0
                nhit = 0
                for j in range(obj_first[o], obj_first[o] + obj_count[o]):
                    if post[j] > 0.0 and (pl_mask[j] >> m) & 1:
                        hit += post[j]
                        nhit += 1
                st = stride[s, o]
                d_found = radix[o] - 1 - digit[r]
                if nhit == nlive[r] or hit >= 1.0:  # certainly seen (as in the search)
                    for i in range(n_out):
                        out_d[i] += d_found * st
                    continue
                # not seen here: the pattern gains m (still possible: a live placement
                # avoids m)
                d_seen = pat2dig[o, pattern[r] | (np.int64(1) << bit)] - digit[r]
                if nhit == 0:
                    for i in range(n_out):
                        out_d[i] += d_seen * st
                else:
                    for i in range(n_out):
                        out_p[n_out + i] = out_p[i] * hit
                        out_d[n_out + i] = out_d[i] + d_found * st
                        out_p[i] = out_p[i] * (1.0 - hit)
                        out_d[i] = out_d[i] + d_seen * st
                    n_out *= 2
            ev = 0.0
            for i in range(n_out):
                ev += out_p[i] * values[base + out_d[i] * n + m]
            e_m[m] = ev
        nc = 0
        for m in range(n):
            if e_m[m] < np.inf:
                cands[nc] = m
                nc += 1
        for c in range(n):
            best = np.inf
            for i in range(nc):
                v = cost[c, cands[i]] + e_m[cands[i]]
                if v < best:
                    best = v
            values[row + c] = best


@njit(cache=True)
def object_digits(visited, found, pb, digits):  # pragma: no cover
    """Each tabled object's digit for a state into ``digits`` (found: ``radix - 1``)."""
    for o in range(pb.n_obj):
        if (found >> o) & 1:
            digits[o] = pb.sub_radix[o] - 1
        else:
            p = np.int64(0)
            for i in range(pb.sub_obj_ns[o]):
                if (visited >> pb.sub_obj_nodes[o, i]) & 1:
                    p |= np.int64(1) << i
            digits[o] = pb.sub_pat2dig[o, p]


@njit(cache=True)
def table_bound(cur, visited, found, pb):  # pragma: no cover
    """``(value, exact)`` from the subset tables for a state; ``(0, False)`` without tables.

    Exact when every unfound object is in one tabled subset; otherwise the largest value over
    the tabled subsets of unfound objects (each a valid bound). The objects' digits are
    computed once; each subset's code is then a sum over its ``k`` members.
    """
    if pb.sub_k == 0:
        return 0.0, False
    digits = np.empty(pb.n_obj, dtype=np.int64)
    object_digits(visited, found, pb, digits)
    dig = np.empty(pb.sub_k, dtype=np.int64)  # (the compact layout's digits by member)
    unfound = pb.full & ~found
    idx = pb.sub_lookup[unfound]
    if idx >= 0:
        return _subset_value(idx, cur, digits, pb, dig), True
    if pb.sub_compact:
        return _compact_max(cur, found, digits, pb, dig), False
    best = 0.0
    for s in range(len(pb.sub_masks)):
        if pb.sub_masks[s] & found:
            continue
        v = _subset_value(s, cur, digits, pb, dig)
        if v > best:
            best = v
    return best, False


@njit(cache=True)
def _compact_max(cur, found, digits, pb, dig):  # pragma: no cover
    """The largest :math:`V_A(c, D)` over the compact tables of unfound objects, in two
    passes: the slot starts of every subset first, then their minima. The reads of the large
    table are cache misses; in the second pass their addresses are independent of one
    another, so the processor overlaps them (measured: see ``formulations/optimal.md``,
    "Lazy child bounds")."""
    n_sub = len(pb.sub_masks)
    starts = np.empty(n_sub, dtype=np.int64)
    which = np.empty(n_sub, dtype=np.int64)
    n = 0
    for s in range(n_sub):
        if pb.sub_masks[s] & found:
            continue
        members = pb.sub_members[s]
        for r in range(len(members)):
            dig[r] = digits[members[r]]
        starts[n] = pb.sub_offset[s] + _compact_base(members, pb.sub_stride[s], pb.sub_radix,
                                                     pb.sub_nunobs, pb.sub_cum, pb.sub_ctot,
                                                     dig)
        which[n] = s
        n += 1
    best = 0.0
    values, unobs, nunobs, cost = pb.sub_values, pb.sub_unobs, pb.sub_nunobs, pb.cost
    for i in range(n):
        members = pb.sub_members[which[i]]
        slot = starts[i]
        low = np.inf
        for r in range(len(members)):
            o = members[r]
            d = digits[o]
            for j in range(nunobs[o, d]):
                v = cost[cur, unobs[o, d, j]] + values[slot]
                slot += 1
                if v < low:
                    low = v
        if low > best and low < np.inf:
            best = low
    return best


@njit(cache=True)
def _subset_value(s, cur, digits, pb, dig):  # pragma: no cover
    """:math:`V_A(c, D)` of subset ``s`` from the objects' ``digits`` (``dig``: scratch of
    ``k`` ints)."""
    members = pb.sub_members[s]
    if pb.sub_compact:
        for r in range(len(members)):
            dig[r] = digits[members[r]]
        start = pb.sub_offset[s] + _compact_base(members, pb.sub_stride[s], pb.sub_radix,
                                                 pb.sub_nunobs, pb.sub_cum, pb.sub_ctot, dig)
        return _compact_min(pb.sub_values, start, members, pb.sub_unobs, pb.sub_nunobs, dig,
                            cur, pb.cost)
    code = np.int64(0)
    for r in range(len(members)):
        o = members[r]
        code += digits[o] * pb.sub_stride[s, o]
    return pb.sub_values[pb.sub_offset[s] + code * pb.n_nodes + cur]
