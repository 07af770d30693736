"""10 x 3 (k10x3 family) seed SEED with the target's limits: 600 s, 8 GB (exact5; a copy of
/work/notes/int4/k10x3_600.py with the seed and the limit as arguments).

Usage: flock /work/notes/bench.lock \
    .venv/bin/python formulations/results/exact5-k10x3.py SEED [LIMIT]
"""
import os
import resource
import sys
import time

import sh_opt

seed = int(sys.argv[1])
limit = float(sys.argv[2]) if len(sys.argv) > 2 else 600.0
print(os.popen("uptime").read().strip(), flush=True)
sh_opt.solve(sh_opt.generate(6, n_objects=3, seed=0))  # loads the compiled kernels
inst = sh_opt.generate(seed=seed, n_nodes=31, n_objects=10, min_locations=3, max_locations=3,
                       exclude_start=True, disjoint=True)
t0, c0 = time.perf_counter(), time.process_time()
r = sh_opt.solve(inst, time_limit=limit, max_memory_bytes=8 << 30)
print(f"seed {seed}: {r.status} cost {r.expected_cost:.1f} bound {r.lower_bound:.1f} "
      f"wall {time.perf_counter() - t0:.0f} s cpu {time.process_time() - c0:.0f} s "
      f"maxrss {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.1f} GB "
      f"states {r.states_expanded} k {r.table_k} {r!r}", flush=True)
print(os.popen("uptime").read().strip(), flush=True)
