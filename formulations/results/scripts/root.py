import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from bench_rollout import kx3

from sh_opt.belief import Belief
from sh_opt.policies._rollout_tables import TableRollout

k = int(sys.argv[1])
seeds = [int(x) for x in sys.argv[2].split(",")]
variants = eval(sys.argv[3])
for s in seeds:
    inst = kx3(k, s)
    b = Belief.prior(inst)
    for st in variants:
        p = TableRollout(**st)
        p.prepare(inst)
        p.choose(b)
        ts = []
        for r in range(3):
            p.prepare(inst)
            t = time.process_time()
            a = p.choose(b)
            ts.append(time.process_time() - t)
        cand, q = p.q_values(b)
        o = np.argsort(q)
        print(
            s,
            st,
            "->",
            a,
            f"{1e3 * min(ts):.1f} ms",
            " ".join(f"{cand[i]}:{q[i]:.0f}" for i in o[:5]),
            len(p.memo_),
        )
