"""Per-call cost of table_bound and state_bound on sampled 10 x 3 states (exact5)."""
import sys
import time

import numpy as np
from numba import njit

import sh_opt
from sh_opt.belief import mask_posterior as _mp
from sh_opt.exact._problem import Problem
from sh_opt.exact.bounds import state_bound
from sh_opt.exact.solve import _with_memory
from sh_opt.exact.tablebase import _subset_value, object_digits, table_bound

mp = njit(cache=True)(_mp)
seed = int(sys.argv[1]) if len(sys.argv) > 1 else 3
inst = sh_opt.generate(seed=seed, n_nodes=31, n_objects=10, min_locations=3, max_locations=3,
                       exclude_start=True, disjoint=True)
prob = Problem(inst, config=_with_memory(None, 8 << 30))
prob.ensure_tables(None)
pb, sc = prob.pb, prob.sc
rng = np.random.default_rng(1)


@njit(cache=True)
def loop_tb(curs, vis, fnd, pb):
    s = 0.0
    for i in range(len(curs)):
        s += table_bound(curs[i], vis[i], fnd[i], pb)[0]
    return s


@njit(cache=True)
def ref_tb(cur, visited, found, pb):
    """The one-pass max of the previous release (reference timing)."""

    digits = np.empty(pb.n_obj, dtype=np.int64)
    object_digits(visited, found, pb, digits)
    dig = np.empty(pb.sub_k, dtype=np.int64)
    best = 0.0
    for s in range(len(pb.sub_masks)):
        if pb.sub_masks[s] & found:
            continue
        v = _subset_value(s, cur, digits, pb, dig)
        if v > best:
            best = v
    return best


@njit(cache=True)
def loop_ref(curs, vis, fnd, pb):
    s = 0.0
    for i in range(len(curs)):
        s += ref_tb(curs[i], vis[i], fnd[i], pb)
    return s


@njit(cache=True)
def loop_sb(curs, vis, fnd, pb, sc):
    s = 0.0
    for i in range(len(curs)):
        mp(pb.pl_obj, pb.pl_prob, pb.pl_mask, vis[i], fnd[i], sc.mass, sc.hpost)
        s += state_bound(curs[i], sc.hpost, fnd[i], pb, sc)
    return s


def states(u, n):
    """Random reachable-looking states: u unfound, each unfound object 0-1 observed nodes."""
    curs, vis, fnd = [], [], []
    sup = [[] for _ in range(10)]
    for j in range(len(pb.pl_obj)):
        sup[pb.pl_obj[j]].append(int(np.log2(pb.pl_mask[j])))
    for _ in range(n):
        un = rng.choice(10, size=u, replace=False)
        f = sum(1 << o for o in range(10) if o not in un)
        v = 0
        for o in range(10):
            if o not in un:
                v |= 1 << int(rng.choice(sup[o]))
            elif rng.random() < 0.4:
                v |= 1 << int(rng.choice(sup[o]))
        curs.append(int(np.log2(v & -v)) if v else 30)
        vis.append(v)
        fnd.append(f)
    return (np.array(curs, dtype=np.int64), np.array(vis, dtype=np.int64),
            np.array(fnd, dtype=np.int64))


loop_tb(*states(8, 10), pb)
loop_sb(*states(8, 10), pb, sc)
loop_ref(*states(8, 10), pb)
for u in (10, 9, 8, 7):
    st = states(u, 20000)
    t = time.process_time()
    loop_tb(*st, pb)
    a = (time.process_time() - t) / 20000
    t = time.process_time()
    loop_sb(*st, pb, sc)
    b = (time.process_time() - t) / 20000
    t = time.process_time()
    r1 = loop_ref(*st, pb)
    c = (time.process_time() - t) / 20000
    r2 = loop_tb(*st, pb)
    assert abs(r1 - r2) <= 1e-9 * abs(r1), (r1, r2)
    print(f"{u} unfound: table_bound {1e6 * a:.1f} us (one-pass {1e6 * c:.1f} us), "
          f"state_bound {1e6 * b:.1f} us", flush=True)
