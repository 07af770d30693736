"""tpp7: the root gap (incumbent - root bound) / root bound of every 100-node TPPLIB file on
the path where ``tree="auto"`` takes its decision (the root loop written for HiGHS's MILP:
dense ``x(delta(T))`` rows), the quantity of the small-gap and hard-gap rules
(``sh_opt.tpp._milp.SMALL_GAP`` / ``HARD_GAP``). The tree is replaced by a stub that returns
at once (both rules are forced to our tree so that the stub is reached; the hard-gap rule's
second root loop is kept out).

    .venv/bin/python formulations/results/scripts/tpp7_root_gaps_auto.py [/work/shared/tpplib]
"""

import glob
import os
import sys
import time

from sh_opt.tpp import _bnb, _milp, read_tpp, solve

folder = sys.argv[1] if len(sys.argv) > 1 else "/work/shared/tpplib"
out: dict = {}


def _stub(m, h, **k):
    out["lb"], out["ub"] = k["root_lb"], k["incumbent"]()
    return _bnb.TreeResult(k["root_lb"], 0, False)


_milp.branch_and_cut = _stub
os.environ["SH_OPT_TPP_SMALL_GAP"] = "1e9"  # every unproven root goes to the (stub) tree
os.environ["SH_OPT_TPP_HARD_GAP"] = "1e9"
files = sorted(glob.glob(f"{folder}/*.tpp") + glob.glob(f"{folder}/bench/*.tpp"))
for f in files:
    inst = read_tpp(f)
    if inst.n_nodes <= _milp.AUTO_TREE_MAX_NODES:
        continue
    t = time.process_time()
    r = solve(inst, time_limit=200)  # tree="auto": the dense root rows of HiGHS's path
    lb, ub = out.pop("lb", r.lower_bound), out.pop("ub", r.cost)
    print(os.path.basename(f), f"lb={lb:.1f} ub={ub:.1f} gap={(ub - lb) / max(lb, 1) * 100:.2f}%"
          f" cpu={time.process_time() - t:.1f}", flush=True)
