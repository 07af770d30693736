"""tpp8 probe 2: branching on a cluster T (down: y(T) = 0; up: x(delta(T)) >= 2) against
branching on one y_i, at the root point of CapEuclideo.100.50.95.5 (hard-gap path, pconn)."""
import sys, time, math
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components
from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit

path = "/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"
R = int(sys.argv[1]) if len(sys.argv) > 1 else 3

def lp(h):
    set_time_limit(h, 300); h.run()
    return h.getInfo().objective_function_value, np.asarray(h.getSolution().col_value)

def rounds(m, h, k):
    obj, col = lp(h)
    for _ in range(k):
        x, y, z = m.split(col)
        if m.separate(x, y, integral=False, families=m.families, z=z) == 0: break
        obj, col = lp(h)
    return obj

def snapshot(m, h):
    return h.getNumRow(), set(m.cut_keys), list(m.row_keys), h.getBasis()

def restore(m, h, s):
    nr, ck, rk, b = s
    now = h.getNumRow()
    if now > nr:
        h.deleteRows(now - nr, np.arange(nr, now, dtype=np.int32))
    m.cut_keys, m.row_keys = ck, rk
    h.setBasis(b)

def side_bounds(m, h, apply, undo):
    s = snapshot(m, h)
    apply()
    v = rounds(m, h, R)
    undo(); restore(m, h, s)
    return v

def stub(m, h, **kw):
    obj, col = lp(h)
    x, y, z = m.split(col)
    n = m.n
    ylo = m.col_lb[m.yoff:m.yoff+n].copy(); yhi = m.col_ub[m.yoff:m.yoff+n].copy()
    markets = np.array([v for v in range(m.n_real) if v != m.root])
    print(f"root lp {obj:.2f} rows {h.getNumRow()}", flush=True)
    t0 = time.process_time()
    # single y_i, 8 most fractional
    fr = markets[np.argsort(np.abs(y[markets] - 0.5))][:8]
    res = []
    for i in fr.tolist():
        c = m.yoff + i
        def dn(): h.changeColBounds(c, 0.0, 0.0)
        def up(): h.changeColBounds(c, 1.0, 1.0)
        def un(): h.changeColBounds(c, float(ylo[i]), float(yhi[i]))
        a = side_bounds(m, h, dn, un); b = side_bounds(m, h, up, un)
        res.append((min(a, b), a, b, i, y[i]))
        print(f"  y_{i}={y[i]:.2f}: down {a-obj:+.1f} up {b-obj:+.1f}", flush=True)
    print(f" single cpu {time.process_time()-t0:.1f}", flush=True)
    # clusters
    t0 = time.process_time()
    seen = set()
    for theta in (0.6, 0.4):
        smask = np.zeros(n, bool); smask[m.root] = True
        smask[markets[y[markets] >= theta]] = True
        if m.dummy is not None: smask[m.dummy] = True
        rest = ~smask
        for eps in (0.05, 0.2, 0.4):
            keep = (x > eps) & rest[m.ei] & rest[m.ej]
            g = csr_matrix((np.ones(int(keep.sum())), (m.ei[keep], m.ej[keep])), shape=(n, n))
            nc, lab = connected_components(g, directed=False)
            for cc in range(nc):
                T = (lab == cc) & rest
                if T.sum() < 2 or y[T].sum() < 0.5: continue
                key = T.tobytes()
                if key in seen: continue
                seen.add(key)
                xd = float(x[T[m.ei] != T[m.ej]].sum())
                idx = np.flatnonzero(T)
                cols = (m.yoff + idx).astype(np.int32)
                def dn(): h.changeColsBounds(len(cols), cols, np.zeros(len(cols)), np.zeros(len(cols)))
                def un(): h.changeColsBounds(len(cols), cols, ylo[idx], yhi[idx])
                def up():
                    cs, vs = m.cut_terms(T)
                    h.addRow(2.0, math.inf, len(cs), cs.astype(np.int32), vs)
                    m.row_keys.append(("branch", key))
                a = side_bounds(m, h, dn, un)
                b = side_bounds(m, h, up, lambda: None)
                print(f"  T |{len(idx)}| y(T)={y[T].sum():.2f} x(dT)={xd:.2f}: down {a-obj:+.1f} up {b-obj:+.1f}", flush=True)
    print(f" cluster cpu {time.process_time()-t0:.1f}", flush=True)
    return _bnb.TreeResult(kw["root_lb"], 0, False)

_milp.branch_and_cut = stub
solve(read_tpp(path), time_limit=600)
