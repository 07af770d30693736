import functools, sys, time, os
from sh_opt.tpp import _milp, read_tpp, solve
r = int(sys.argv[1])
_milp.branch_and_cut = functools.partial(_milp.branch_and_cut, max_rounds=r)
t = time.perf_counter(); c = time.process_time()
res = solve(read_tpp("/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"), time_limit=float(os.environ.get("TL", 110)))
print(f"rounds={r}: {res.status} cost={res.cost} lb={res.lower_bound} wall={time.perf_counter()-t:.1f} cpu={time.process_time()-c:.1f}", flush=True)
