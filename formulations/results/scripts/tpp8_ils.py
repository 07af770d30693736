import time, sys, os, numpy as np
from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit
K = int(sys.argv[1]) if len(sys.argv) > 1 else 200
path = sys.argv[2] if len(sys.argv) > 2 else "/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"
def stub(m, h, **kw):
    set_time_limit(h, 300); h.run()
    col = np.asarray(h.getSolution().col_value); x, y, z = m.split(col)
    inc = kw["incumbent"]; sf = kw["search_from"]
    import sh_opt.tpp._milp as M
    route0 = CUR["inc"].route
    rng = np.random.default_rng(int(os.environ.get("SEED", 0)))
    n = m.n_real; root = m.root
    w = np.clip(y[:n], 0.02, 1.0); w[root] = 0
    t = time.perf_counter()
    for k in range(K):
        r = CUR["inc"].route
        vis = [v for v in r if v != root]
        nd = int(rng.integers(1, 4)); na = int(rng.integers(1, 4))
        drop = set(rng.choice(vis, size=min(nd, len(vis)), replace=False).tolist())
        un = np.array([v for v in range(n) if v not in set(r)])
        pa = w[un] / w[un].sum()
        add = rng.choice(un, size=min(na, len(un)), replace=False, p=pa).tolist()
        start = [v for v in vis if v not in drop] + add
        before = inc()
        sf(start)
        if inc() < before:
            print(f"kick {k}: {before} -> {inc()}  t={time.perf_counter()-t:.2f}", flush=True)
    print(f"{K} kicks {time.perf_counter()-t:.2f}s best {inc()}")
    return _bnb.TreeResult(kw["root_lb"], 0, False)
# capture inc: wrap _Incumbent
CUR = {}
orig = _milp._Incumbent
class Cap(orig):
    def __init__(self, *a, **k):
        super().__init__(*a, **k); CUR["inc"] = self
_milp._Incumbent = Cap
_milp.branch_and_cut = stub
import os; os.environ["SH_OPT_TPP_WORKERS"] = "1"
solve(read_tpp(path), time_limit=300)
