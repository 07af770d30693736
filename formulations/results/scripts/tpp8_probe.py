"""tpp8 probe: cluster purchase cuts at the root point of CapEuclideo.100.50.95.5.

P_k >= f_k(S) - sum_j (f_k(S) - f_k(S u T_j)) * x(delta(T_j)) / 2
"""
import sys, time, math
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit

path = sys.argv[1] if len(sys.argv) > 1 else "/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"

def lp(h):
    set_time_limit(h, 300); h.run()
    return h.getInfo().objective_function_value, np.asarray(h.getSolution().col_value)

def fk(m, k, smask):
    offs = m.offers_of[k]; mk = m.oi[offs]
    sel = smask[mk]
    pr = m.price[mk[sel], k]; uu = m.u[mk[sel], k]
    need = float(m.demand[k]); cost = 0.0
    for o in np.argsort(pr, kind="stable"):
        t = min(need, uu[o]); cost += t * pr[o]; need -= t
        if need <= 1e-9: return cost
    return math.inf

def xdelta(m, x, tmask):
    e = tmask[m.ei] != tmask[m.ej]
    return float(x[e].sum())

def evaluate(m, x, y, z, smask, clusters):
    tot = 0.0; nv = 0
    rows = []
    for k in m.products.tolist():
        fs = fk(m, k, smask)
        if not math.isfinite(fs): continue
        offs = m.offers_of[k]
        pk = float((m.price[m.oi[offs], k] * z[offs]).sum())
        rhs = fs
        for T in clusters:
            d = fs - fk(m, k, smask | T)
            if d > 0: rhs -= d * xdelta(m, x, T) / 2
        if rhs - pk > 1e-6:
            tot += rhs - pk; nv += 1
    return tot, nv

def stub(m, h, **kw):
    obj, col = lp(h)
    x, y, z = m.split(col)
    n = m.n
    markets = np.array([v for v in range(m.n_real) if v != m.root])
    print(f"root lp {obj:.2f}  purchase {float((m.price[m.oi, m.ok]*z).sum()):.1f}", flush=True)
    for theta in (0.99, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3):
        smask = np.zeros(n, bool); smask[m.root] = True
        smask[markets[y[markets] >= theta]] = True
        if m.dummy is not None: smask[m.dummy] = True
        rest = ~smask
        # singletons
        single = [np.eye(1, n, i, dtype=bool)[0] for i in np.flatnonzero(rest & (y > 1e-9))]
        s1 = evaluate(m, x, y, z, smask, single)
        out = []
        for eps in (1e-6, 0.1, 0.3, 0.5):
            keep = (x > eps) & rest[m.ei] & rest[m.ej]
            g = csr_matrix((np.ones(int(keep.sum())), (m.ei[keep], m.ej[keep])), shape=(n, n))
            nc, lab = connected_components(g, directed=False)
            cl = []
            for c in range(nc):
                T = (lab == c) & rest
                if T.any() and (y[T] > 1e-9).any(): cl.append(T)
            out.append((eps, len(cl), evaluate(m, x, y, z, smask, cl)))
        print(f"theta {theta}: |S|={int(smask.sum())} singles viol {s1[0]:.1f} ({s1[1]} prod); "
              + "; ".join(f"eps {e}: {nc} cl viol {v[0]:.1f} ({v[1]})" for e, nc, v in out), flush=True)
    return _bnb.TreeResult(kw["root_lb"], 0, False)

_milp.branch_and_cut = stub
inst = read_tpp(path)
solve(inst, time_limit=300)
