"""Profile of the exact search on a k x 3 hunt (exact5): tables vs search time, memo entries
by number of unfound objects, and the table bound's shortfall at states the search proved.

Usage: .venv/bin/python formulations/results/exact5-profile.py SEED TARGET MAX_STATES [N_OBJ]
"""
import sys
import time

import numpy as np

import sh_opt
from sh_opt.exact._problem import Problem, _kernel, _Table
from sh_opt.exact.bounds import state_bound
from sh_opt.exact.solve import _policy_value, _ratio_value, _with_memory
from sh_opt.exact.tablebase import table_bound

seed, target, max_states = int(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3])
n_obj = int(sys.argv[4]) if len(sys.argv) > 4 else 10
inst = sh_opt.generate(seed=seed, n_nodes=3 * n_obj + 1, n_objects=n_obj, min_locations=3,
                       max_locations=3, exclude_start=True, disjoint=True)
K = _kernel()
prob = Problem(inst, config=_with_memory(None, 8 << 30))
t, c = time.perf_counter(), time.process_time()
prob.ensure_tables(None)
print(f"tables k={prob.tables.k} n={len(prob.tables.masks)} "
      f"{prob.tables.values.nbytes / 2**30:.2f} GiB wall {time.perf_counter() - t:.1f} "
      f"cpu {time.process_time() - c:.1f}", flush=True)
root = (prob.local[inst.start], 0, 0, True)
memo = _Table()
t, c = time.perf_counter(), time.process_time()
ratio = _ratio_value(prob, root)[0]
look = _policy_value(prob, memo, root)[0]
print(f"ratio {ratio:.1f} look-ahead {look:.1f} wall {time.perf_counter() - t:.1f}", flush=True)
cur, visited, found, observe = root
t, c = time.perf_counter(), time.process_time()
while True:
    memo.ctr[K.C_MAX_EXPAND] = max_states
    memo.ctr[K.C_ABORT] = 0
    value, exact = K.search(cur, visited, found, target, 0, observe, prob.pb, memo.arrays,
                            prob.sc, memo.ctr)
    if memo.ctr[K.C_FULL]:
        memo.grow()
        continue
    break
wall, cpu = time.perf_counter() - t, time.process_time() - c
print(f"search target {target}: value {value:.2f} exact {exact} abort {memo.ctr[K.C_ABORT]} "
      f"expanded {memo.ctr[K.C_EXPANDED]} entries {memo.ctr[K.C_ENTRIES]} wall {wall:.1f} "
      f"cpu {cpu:.1f} ({1e6 * cpu / max(1, memo.ctr[K.C_EXPANDED]):.0f} us/exp)", flush=True)
keys, vals, flags, acts = memo.arrays
sel = keys != -1
L = prob.pb.n_nodes
F = (keys[sel] >> L) // L
nun = np.array([n_obj - bin(int(f)).count("1") for f in F])
fl = flags[sel]
for u in range(n_obj, 0, -1):
    m = nun == u
    print(f"unfound {u}: entries {m.sum()} exact {(fl[m] == 1).sum()} bound {(fl[m] == 0).sum()}")
# shortfall of the bounds at exact entries (7+ unfound) the search proved
rows = np.flatnonzero(sel)
rng = np.random.default_rng(0)
sc = prob.sc
for u in (7, 8, 9):
    idx = rows[(nun == u) & (fl == 1)]
    if len(idx) == 0:
        continue
    idx = rng.choice(idx, size=min(500, len(idx)), replace=False)
    rt, rs = [], []
    for i in idx:
        key = int(keys[i])
        V = key & ((1 << L) - 1)
        f = (key >> L) // L
        c_ = (key >> L) % L
        tv, _ = table_bound(c_, V, f, prob.pb)
        K.mask_posterior(prob.pb.pl_obj, prob.pb.pl_prob, prob.pb.pl_mask, V, f, sc.mass,
                         sc.hpost)
        sv = state_bound(c_, sc.hpost, f, prob.pb, sc)
        rt.append(tv / vals[i])
        rs.append(sv / vals[i])
    rt, rs = np.array(rt), np.array(rs)
    print(f"exact entries, {u} unfound: table/exact mean {rt.mean():.4f} min {rt.min():.4f} "
          f"state/exact mean {rs.mean():.4f}; state > table at {(rs > rt).mean():.1%}")
# which objects are still unfound at the states the search stores (7-9 unfound)
for u in (7, 8, 9):
    m = nun == u
    ff = F[m]
    share = [float(np.mean(((ff >> o) & 1) == 0)) for o in range(n_obj)]
    print(f"{u} unfound: share unfound by object " + " ".join(f"{s:.2f}" for s in share))
    sets, counts = np.unique(ff, return_counts=True)
    top = np.argsort(-counts)[:5]
    print(f"   {len(sets)} found sets; top shares "
          + " ".join(f"{bin(int(sets[i]))}:{counts[i] / m.sum():.3f}" for i in top))
