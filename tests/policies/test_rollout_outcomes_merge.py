"""table-rollout's outcome kernel is written once: ``outcomes`` is ``_outcomes_a`` on ``d``.

Before, ``_rollout_kernels`` held two copies of the outcome distribution of a look: ``outcomes``
(1-D ``out_p``/``out_m``, read off the NamedTuple) and ``_outcomes_a`` (the arrays, a row of a
2-D ``out_p``/``out_m``). They are merged; the old ``outcomes`` is kept here, verbatim, as the
reference, and the merged kernel must give its numbers bit for bit, into the row asked for and
no other, on random beliefs of random instances.
"""

from __future__ import annotations

import numpy as np
from conftest import random_beliefs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit

import sh_opt
from sh_opt.policies import _rollout_kernels as kern
from sh_opt.policies._rollout_core import build_arrays, local_state


@njit(cache=False)
def _old_outcomes(a, post, nlive, d, hit, nhit, out_p, out_m):  # pragma: no cover
    """The pre-merge ``outcomes`` of ``sh_opt/policies/_rollout_kernels.py`` (fe15d3f)."""
    node_pl, pl_obj = d.node_pl, d.pl_obj
    hit[:] = 0.0
    nhit[:] = 0
    for r in range(d.node_ptr[a], d.node_ptr[a + 1]):
        j = node_pl[r]
        if post[j] > 0.0:
            o = pl_obj[j]
            hit[o] += post[j]
            nhit[o] += 1
    n_out = 1
    out_p[0] = 1.0
    out_m[0] = 0
    for o in range(d.n_obj):
        if nhit[o] == 0:
            continue
        bit = np.int64(1) << o
        q = min(hit[o], 1.0)
        if q >= 1.0 or nhit[o] == nlive[o]:
            for i in range(n_out):
                out_m[i] |= bit
        else:
            for i in range(n_out):
                out_p[n_out + i] = out_p[i] * q
                out_m[n_out + i] = out_m[i] | bit
                out_p[i] = out_p[i] * (1.0 - q)
            n_out *= 2
    return n_out


@njit(cache=False)
def _both(a, visited, found, d, row):  # pragma: no cover
    """The old and the merged kernel at one state; the merged one into row ``row`` of arrays
    filled with a sentinel (-7) elsewhere."""
    k = d.n_obj
    post = np.empty(len(d.pl_obj))
    nlive = np.empty(k, dtype=np.int64)
    kern.posterior(visited, found, d, np.empty(k), post, nlive)
    old_p = np.full(d.max_out, -7.0)
    old_m = np.full(d.max_out, -7, dtype=np.int64)
    n_old = _old_outcomes(a, post, nlive, d, np.full(k, 3.0), np.full(k, 3, dtype=np.int64),
                          old_p, old_m)
    new_p = np.full((row + 2, d.max_out), -7.0)
    new_m = np.full((row + 2, d.max_out), -7, dtype=np.int64)
    n_new = kern.outcomes(a, post, nlive, d, np.full(k, 3.0), np.full(k, 3, dtype=np.int64),
                          new_p, new_m, row)
    return n_old, old_p, old_m, n_new, new_p, new_m


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(4, 10), n_objects=st.integers(1, 5), seed=st.integers(0, 10**6),
       row=st.integers(0, 3))
def test_the_merged_outcome_kernel_gives_the_old_numbers_bit_for_bit(n_nodes, n_objects, seed,
                                                                     row):
    """Every local node (candidates and nodes with nothing left) at up to five beliefs along
    a random hunt, into any row."""
    inst = sh_opt.generate(n_nodes, n_objects=n_objects, seed=seed, max_locations=3,
                           exclude_start=True)
    d, nodes = build_arrays(inst, 0)
    local = {int(g): i for i, g in enumerate(nodes)}
    for b in random_beliefs(inst, seed, 4):
        visited, _cur = local_state(b, local)
        for a in range(d.n_nodes):
            n_old, old_p, old_m, n_new, new_p, new_m = _both(a, np.int64(visited),
                                                             np.int64(b.found), d, row)
            assert n_new == n_old
            np.testing.assert_array_equal(new_p[row, :n_new], old_p[:n_old])
            np.testing.assert_array_equal(new_m[row, :n_new], old_m[:n_old])
            others = np.arange(len(new_p)) != row
            assert (new_p[others] == -7.0).all() and (new_m[others] == -7).all()
            assert (new_p[row, n_new:] == -7.0).all()  # nothing written past the outcomes
