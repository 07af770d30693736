"""LP re-solve speed at the hard root of CapEuclideo.100.50.95.5: branch on 12 fractional y,
re-solve from the root basis; variants: as is, fixed columns deleted, HiGHS options."""
import sys, time, math
import numpy as np
import highspy
from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit

variant = sys.argv[1] if len(sys.argv) > 1 else "base"

def stub(m, h, **kw):
    set_time_limit(h, 300); h.run()
    obj = h.getInfo().objective_function_value
    col = np.asarray(h.getSolution().col_value)
    x, y, z = m.split(col)
    n = m.n
    markets = np.array([v for v in range(m.n_real) if v != m.root])
    fr = markets[np.argsort(np.abs(y[markets] - 0.5))][:12]
    cols = [m.yoff + int(i) for i in fr]
    if variant == "delete":
        fixed = np.flatnonzero(m.col_ub[: m.ne] == 0).astype(np.int32)
        # y columns shift by len(fixed) when edges before them are deleted
        h.deleteCols(len(fixed), fixed)
        cols = [c - len(fixed) for c in cols]
        set_time_limit(h, 300); h.run()
        print("after delete: obj", h.getInfo().objective_function_value, "iters", h.getInfo().simplex_iteration_count, "cols", h.getNumCol())
    elif variant.startswith("opt:"):
        for kv in variant[4:].split(","):
            k, v = kv.split("=")
            h.setOptionValue(k, int(v))
    base_basis = h.getBasis()
    lo = np.asarray(h.getLp().col_lower_); hi = np.asarray(h.getLp().col_upper_)
    tt, it = [], []
    for rep in range(2):
        for c in cols:
            for a, b in ((0.0, 0.0), (1.0, 1.0)):
                h.changeColBounds(c, a, b)
                t = time.perf_counter(); h.run(); tt.append(time.perf_counter() - t)
                it.append(h.getInfo().simplex_iteration_count)
                h.changeColBounds(c, float(lo[c]), float(hi[c]))
                h.setBasis(base_basis)
    tt, it = np.array(tt), np.array(it)
    print(f"{variant}: root {obj:.2f} cols {h.getNumCol()} rows {h.getNumRow()}: median {np.median(tt)*1e3:.0f} ms, "
          f"mean {tt.mean()*1e3:.0f} ms, iters median {np.median(it):.0f}, ms/iter {1e3*tt.sum()/it.sum():.2f}", flush=True)
    return _bnb.TreeResult(kw["root_lb"], 0, False)

_milp.branch_and_cut = stub
solve(read_tpp("/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"), time_limit=300)
