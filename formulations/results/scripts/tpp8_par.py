import sys, time, os
from sh_opt.tpp import _milp, read_tpp, solve
_milp.HARD_ROUNDS = int(sys.argv[1])
f = sys.argv[2] if len(sys.argv) > 2 else "CapEuclideo.100.50.95.5"
t = time.perf_counter()
r = solve(read_tpp(f"/work/shared/tpplib/bench/{f}.tpp"), time_limit=float(os.environ.get("TL", 200)))
print(f"{f} rounds={sys.argv[1]} workers={os.environ.get('SH_OPT_TPP_WORKERS','auto')}: {r.status.value} cost={r.cost} lb={r.lower_bound} wall={time.perf_counter()-t:.1f}", flush=True)
