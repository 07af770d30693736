import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
from bench_rollout import kx3

import sh_opt
from sh_opt.policies._rollout_tables import TableRollout


class Rec(TableRollout):
    name = "table-rollout"

    def choose(self, belief):
        a = super().choose(belief)
        self.seen_ = getattr(self, "seen_", {})
        self.seen_[belief.key] = belief
        return a


class Hybrid(TableRollout):
    name = "table-rollout"
    override = {}

    def choose(self, belief):
        if belief.key in self.override:
            return self.override[belief.key]
        return super().choose(belief)


k, s = int(sys.argv[1]), int(sys.argv[2])
opt = float(sys.argv[3])
inst = kx3(k, s)
D = Rec()
t = time.time()
ev = sh_opt.evaluate(inst, D)
print(
    "default",
    ev.expected_cost,
    f"{100 * (ev.expected_cost / opt - 1):+.3f}%",
    f"{time.time() - t:.1f}s",
    len(D.seen_),
)
V = TableRollout(top=8, top3=4, work_q1=0, work_cheap=0, work_q3=0)
V.prepare(inst)
diffs = []
for key, b in D.seen_.items():
    a = D.decisions_[key]
    av = V.choose(b)
    if av != a:
        cand, q = D.q_values(b)
        o = np.sort(q[np.isfinite(q)])
        cv, qv = V.q_values(b)
        ov = np.sort(qv[np.isfinite(qv)])
        diffs.append((key, b, av))
        print(
            f"diff at depth {bin(b.visited).count('1')} found {b.found:b} node {b.node}: D->{a} V->{av}; D gap best2 {(o[1] - o[0]) / o[0]:.4%} V gap {(ov[1] - ov[0]) / ov[0]:.4%}; D q[a]={q[list(cand).index(a)]:.1f} q[av]={q[list(cand).index(av)]:.1f}; V q[a]={qv[list(cv).index(a)]:.1f} q[av]={qv[list(cv).index(av)]:.1f}"
        )
print(len(diffs), "diffs")
for key, b, av in diffs:
    H = Hybrid()
    H.override = {key: av}
    ev2 = sh_opt.evaluate(inst, H)
    print(
        f"override depth {bin(b.visited).count('1')} found {b.found:b}: {ev2.expected_cost:.1f} {100 * (ev2.expected_cost / opt - 1):+.3f}%"
    )
