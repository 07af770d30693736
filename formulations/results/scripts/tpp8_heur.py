import time, numpy as np
from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit
def stub(m, h, **kw):
    set_time_limit(h, 300); h.run()
    col = np.asarray(h.getSolution().col_value); x, y, z = m.split(col)
    inc = kw["incumbent"]; sf = kw["search_from"]
    order = np.argsort(-y[:m.n_real], kind="stable")
    print("start", inc())
    for th in (0.9, 0.8, 0.7, 0.6, 0.5, 0.45, 0.4, 0.35, 0.3, 0.25, 0.2, 0.15, 0.1, 0.05, 0.01):
        t = time.perf_counter()
        sf([int(v) for v in order if y[v] > th])
        print(f"theta {th}: {inc()}  ({time.perf_counter()-t:.2f}s, {int((y[:m.n_real]>th).sum())} nodes)", flush=True)
    return _bnb.TreeResult(kw["root_lb"], 0, False)
_milp.branch_and_cut = stub
import os; os.environ["SH_OPT_TPP_WORKERS"] = "1"
solve(read_tpp("/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"), time_limit=300)
