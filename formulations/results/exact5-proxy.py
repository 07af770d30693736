"""Cheap proxy of the exact search (exact5): CPU seconds of one search run from scratch at a
fixed target on a k x 3 hunt, the tables cached on disk between runs (same tables).

Usage: .venv/bin/python formulations/results/exact5-proxy.py SEED TARGET [MAX_STATES]
       [--n-obj 10] [--no-lazy]
"""
import argparse
import os
import pickle
import time

import sh_opt
from sh_opt.exact._problem import Problem, SearchConfig, _kernel, _Table
from sh_opt.exact.solve import _with_memory

ap = argparse.ArgumentParser()
ap.add_argument("seed", type=int)
ap.add_argument("target", type=float)
ap.add_argument("max_states", type=int, nargs="?", default=10**9)
ap.add_argument("--n-obj", type=int, default=10)
ap.add_argument("--no-lazy", action="store_true")
a = ap.parse_args()
n = a.n_obj
inst = sh_opt.generate(seed=a.seed, n_nodes=3 * n + 1, n_objects=n, min_locations=3,
                       max_locations=3, exclude_start=True, disjoint=True)
K = _kernel()
cfg = _with_memory(SearchConfig(lazy_bounds=not a.no_lazy), 8 << 30)
prob = Problem(inst, config=cfg)
cache = f"/tmp/exact5-tabcache-n{n}-s{a.seed}.pkl"
t = time.process_time()
if os.path.exists(cache):
    with open(cache, "rb") as fh:
        prob.tables = pickle.load(fh)
    prob.pb = prob.pb._replace(**prob.tables.fields(), lazy_bounds=int(not a.no_lazy))
    prob._tables_built = True
else:
    prob.ensure_tables(None)
    with open(cache, "wb") as fh:
        pickle.dump(prob.tables, fh, protocol=5)
print(f"tables k={prob.tables.k} ({time.process_time() - t:.1f} CPU s)", flush=True)
K.search(prob.local[inst.start], 0, 0, 1.0, 0, True, prob.pb, _Table().arrays, prob.sc,
         _Table().ctr)  # (compiled)
memo = _Table()
root = (prob.local[inst.start], 0, 0, True)
t, w = time.process_time(), time.perf_counter()
while True:
    memo.ctr[K.C_MAX_EXPAND] = a.max_states
    memo.ctr[K.C_ABORT] = 0
    value, exact = K.search(root[0], 0, 0, a.target, 0, True, prob.pb, memo.arrays, prob.sc,
                            memo.ctr)
    if memo.ctr[K.C_FULL]:
        memo.grow()
        continue
    break
print(f"seed {a.seed} target {a.target} lazy {not a.no_lazy}: value {value:.2f} exact {exact} "
      f"aborted {memo.ctr[K.C_ABORT]} expanded {memo.ctr[K.C_EXPANDED]} entries "
      f"{memo.ctr[K.C_ENTRIES]} cpu {time.process_time() - t:.1f} s wall "
      f"{time.perf_counter() - w:.1f} s", flush=True)
