"""tpp7: cheap checks at the root point of a hard file (CapEuclideo.100.50.95.5 by default),
before building anything into the tree: the hard-gap path's root loop (pconn), then

* ``card``: the LP bound with the number of visited markets fixed, ``sum y = k`` (a few of
  our separation rounds after fixing), for k around the LP's ``sum y``;
* ``blossom``: the most violated generalised 2-matching (blossom) inequality
  ``x(E(H)) + x(F) - y(H) <= (|F| - 1) / 2`` over the cuts of a Gomory-Hu tree of the
  weights ``min(x_e, 1 - x_e)`` (teeth: edges off the root, ``x_e <= 1``), with the best odd
  tooth set for each ``H``; rounds of adding them and re-solving (with our families).

    .venv/bin/python formulations/results/scripts/tpp7_root_probe.py [FILE] [card|blossom]...
"""

import math
import sys
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from sh_opt.tpp import _bnb, _milp, read_tpp, solve
from sh_opt.tpp._formulation import set_time_limit

path = sys.argv[1] if len(sys.argv) > 1 else "/work/shared/tpplib/bench/CapEuclideo.100.50.95.5.tpp"
what = sys.argv[2:] or ["card", "blossom"]


def lp(h):
    set_time_limit(h, 300)
    h.run()
    return h.getInfo().objective_function_value, np.asarray(h.getSolution().col_value)


def rounds(m, h, k=5):
    obj, col = lp(h)
    for _ in range(k):
        x, y, z = m.split(col)
        if m.separate(x, y, integral=False, families=m.families, z=z) == 0:
            break
        obj, col = lp(h)
    return obj, col


def gomory_hu(n, ei, ej, w):
    """Gusfield's Gomory-Hu tree: parent, cut value and the sink side of each tree edge."""
    scale = 1e6
    cap = np.rint(w * scale).astype(np.int64)
    keep = cap > 0
    g = csr_matrix((np.concatenate([cap[keep], cap[keep]]),
                    (np.concatenate([ei[keep], ej[keep]]), np.concatenate([ej[keep], ei[keep]]))),
                   shape=(n, n)).astype(np.int32)
    parent = np.zeros(n, int)
    sides = []
    for s in range(1, n):
        t = parent[s]
        r = maximum_flow(g, s, t)
        resid = g - r.flow
        # source side: reachable from s in the residual graph
        seen = np.zeros(n, bool)
        seen[s] = True
        stack = [s]
        rr = resid.tocsr()
        while stack:
            v = stack.pop()
            for p in range(rr.indptr[v], rr.indptr[v + 1]):
                u = rr.indices[p]
                if rr.data[p] > 0 and not seen[u]:
                    seen[u] = True
                    stack.append(u)
        sides.append(seen.copy())
        for v in range(s + 1, n):
            if seen[v] and parent[v] == t:
                parent[v] = s
    return sides


def best_blossom(m, x, y, hmask, tooth_ok):
    inside = hmask[m.ei] & hmask[m.ej]
    cross = np.flatnonzero(hmask[m.ei] != hmask[m.ej])
    cand = cross[tooth_ok[cross]]
    gain = x[cand] - 0.5
    f = list(cand[gain > 0])
    if len(f) % 2 == 0:
        pos = cand[gain > 0]
        neg = cand[gain <= 0]
        opts = []
        if len(pos):
            opts.append(("drop", pos[np.argmin(x[pos])], -(x[pos].min() - 0.5)))
        if len(neg):
            opts.append(("add", neg[np.argmax(x[neg])], x[neg].max() - 0.5))
        if not opts:
            return None
        op, e, _ = max(opts, key=lambda o: o[2])
        f = [g for g in f if g != e] if op == "drop" else f + [e]
    if not f:
        return None
    f = np.array(f, int)
    hn = np.flatnonzero(hmask)
    lhs = x[inside].sum() + x[f].sum() - y[hn].sum()
    rhs = (len(f) - 1) / 2
    return lhs - rhs, np.flatnonzero(inside), f, hn


out = {}


def stub(m, h, **k):
    t = time.process_time()
    root_lb = k["root_lb"]
    obj0, col0 = lp(h)
    x, y, z = m.split(col0)
    n = m.n
    markets = np.array([v for v in range(m.n_real) if v != m.root])
    print(f"root: lb={root_lb:.2f} lp={obj0:.2f} incumbent={k['incumbent']():.1f} "
          f"sum y(markets)={y[markets].sum():.2f} rows={h.getNumRow()} "
          f"fixed0={int((m.col_ub[:m.ne] == 0).sum())}", flush=True)
    if "card" in what:
        nr = h.getNumRow()
        idx = (m.yoff + markets).astype(np.int32)
        for kk in range(int(y[markets].sum()) - 2, int(y[markets].sum()) + 6):
            h.addRow(kk, kk, len(idx), idx, np.ones(len(idx)))
            ob, _ = rounds(m, h, 5)
            print(f"  sum y = {kk}: lp {ob:.2f}", flush=True)
            h.deleteRows(1, np.array([nr], np.int32))
            nr = h.getNumRow()
        print(f"  card cpu {time.process_time() - t:.1f}", flush=True)
    if "blossom" in what:
        tooth_ok = (m.ei != m.root) & (m.ej != m.root) & (m.col_ub[:m.ne] <= 1)
        if m.open:
            tooth_ok &= (m.ei != m.dummy) & (m.ej != m.dummy)
        obj, col = lp(h)
        for rnd in range(8):
            x, y, z = m.split(col)
            w = np.where(tooth_ok, np.minimum(x, 1 - x), x)
            sides = gomory_hu(n, m.ei, m.ej, np.maximum(w, 0))
            comps = sides + [~s for s in sides]
            # Padberg-Hong: components of the fractional edges
            from scipy.sparse.csgraph import connected_components
            fr = (x > 1e-6) & (x < 1 - 1e-6)
            g = csr_matrix((np.ones(int(fr.sum())), (m.ei[fr], m.ej[fr])), shape=(n, n))
            nc, lab = connected_components(g, directed=False)
            comps += [lab == c for c in range(nc)]
            found = {}
            for hm in comps:
                if hm.sum() < 2 or (~hm).sum() < 1:
                    continue
                r = best_blossom(m, x, y, hm, tooth_ok)
                if r is not None and r[0] > 1e-4:
                    key = hm.tobytes() + r[2].tobytes()
                    found[key] = r
            viol = sorted((r[0] for r in found.values()), reverse=True)
            print(f"  blossom round {rnd}: lp {obj:.2f} violated {len(viol)} "
                  f"max {viol[0] if viol else 0:.3f} teeth "
                  f"{[len(r[2]) for r in list(found.values())[:8]]}", flush=True)
            if not viol:
                break
            for r in found.values():
                _, inn, f, hn = r
                cols = np.concatenate([inn, f, m.yoff + hn]).astype(np.int32)
                vals = np.concatenate([np.ones(len(inn) + len(f)), -np.ones(len(hn))])
                h.addRow(-math.inf, (len(f) - 1) / 2, len(cols), cols, vals)
            obj, col = rounds(m, h, 3)
        print(f"  blossom cpu {time.process_time() - t:.1f}", flush=True)
    return _bnb.TreeResult(root_lb, 0, False)


_milp.branch_and_cut = stub
inst = read_tpp(path)
t = time.process_time()
solve(inst, time_limit=300)
print(f"total cpu {time.process_time() - t:.1f}")
