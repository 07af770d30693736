"""Compiled kernels of ``bayes-open-loop`` (numba; imported on first use only).

The same computations as the numpy versions in :mod:`sh_opt.policies.bayes`, written as plain
loops: at 16 candidate nodes they are about 8x faster than the vectorised numpy DP, which
gathers and scatters whole layers of subsets (measured by ``benchmarks/bench_bayes.py``).
Subsets ``S`` are bitmasks over the candidate nodes; ``S | (1 << w)`` is larger than ``S``, so
a single sweep from the full set down to the empty set respects every dependency.

The kernels take their inputs as NamedTuples (:class:`LivePlacements`, :class:`OpenLoop`,
defined in :mod:`sh_opt.policies.bayes` without importing numba), which numba compiles as
typed tuples: fields are read by name, not by position.
"""

from __future__ import annotations

import numba
import numpy as np

from .bayes import LivePlacements, OpenLoop

__all__ = ["unfinished", "first_node_values"]


@numba.njit(cache=True)
def unfinished(live: LivePlacements) -> np.ndarray:  # pragma: no cover - compiled
    """``Q[S] = 1 - prod_o (1 - miss_o(S))``, ``miss_o(S)`` = posterior mass disjoint from S."""
    masks, cols, probs = live.masks, live.cols, live.probs
    n_objects, m = live.n_objects, live.n_candidates
    q = np.empty(1 << m)
    miss = np.empty(n_objects)
    for s in range(1 << m):
        miss[:] = 0.0
        for j in range(len(masks)):
            if masks[j] & s == 0:
                miss[cols[j]] += probs[j]
        seen = 1.0
        for o in range(n_objects):
            seen *= min(max(1.0 - miss[o], 0.0), 1.0)
        q[s] = min(max(1.0 - seen, 0.0), 1.0)
    return q


@numba.njit(cache=True)
def first_node_values(problem: OpenLoop) -> np.ndarray:  # pragma: no cover - compiled
    """Held–Karp backwards: ``G(S, v) = min_{w not in S} Q(S) e[v, w] + G(S + w, w)``.

    Returns ``first[a] + G({a}, a)`` for every candidate ``a``. ``g`` is stored ``(m, 2^m)``
    so that the sweep over ``S`` reads and writes every row sequentially.
    """
    q, e, first = problem.q, problem.e, problem.first
    m = e.shape[0]
    full = (1 << m) - 1
    g = np.empty((m, 1 << m))
    g[:, full] = 0.0
    ins = np.empty(m, np.int64)
    outs = np.empty(m, np.int64)
    for s in range(full - 1, 0, -1):
        qs = q[s]
        ni = 0
        no = 0
        for i in range(m):
            if (s >> i) & 1:
                ins[ni] = i
                ni += 1
            else:
                outs[no] = i
                no += 1
        for a in range(ni):
            v = ins[a]
            best = np.inf
            for b in range(no):
                w = outs[b]
                val = qs * e[v, w] + g[w, s | (1 << w)]
                if val < best:
                    best = val
            g[v, s] = best
    out = np.empty(m)
    for a in range(m):
        out[a] = first[a] + g[a, 1 << a]
    return out
