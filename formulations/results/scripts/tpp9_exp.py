"""Experiment driver: CapEuclideo.100.50.95.5 with tree knobs from the environment.
PURGE=k (purge_every), ROUNDS=r, TL=s, WORKERS via SH_OPT_TPP_WORKERS."""
import os, sys, time
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parents[3]))
from sh_opt.tpp import _milp, read_tpp, solve
_milp.HARD_ROUNDS = int(os.environ.get("ROUNDS", 3))
purge = os.environ.get("PURGE")
for name in ("branch_and_cut", "branch_and_cut_parallel"):
    orig = getattr(_milp, name)
    def wrap(*a, _orig=orig, **k):
        if purge is not None:
            k["purge_every"] = int(purge)
        return _orig(*a, **k)
    setattr(_milp, name, wrap)
f = sys.argv[1] if len(sys.argv) > 1 else "CapEuclideo.100.50.95.5"
t = time.perf_counter()
r = solve(read_tpp(f"/work/shared/tpplib/bench/{f}.tpp"), time_limit=float(os.environ.get("TL", 100)))
print(f"RESULT {f} purge={purge} rounds={_milp.HARD_ROUNDS} workers={os.environ.get('SH_OPT_TPP_WORKERS','auto')}: "
      f"{r.status.value} cost={r.cost} lb={r.lower_bound} wall={time.perf_counter()-t:.1f}", flush=True)
