"""Scratch (mcts7, the brief's third idea): does the default ``mcts`` visit low-probability
nodes that turn out empty? Along the hunts of ``sample_arrangements(inst, hunts, seed)``: each
visit's ``p_any`` (P(something unfound is seen there)) when it was chosen, whether it showed
nothing, and the travel paid for it, binned by ``p_any``; for each empty visit, whether the
order's other nodes could still have covered all its live objects (always, by definition of
a candidate with p_any < 1: they are the objects' other places).

    .venv/bin/python formulations/results/scripts/mcts7_empty.py tpp100 0 12
"""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _paired import inst_of  # noqa: E402

from sh_opt.belief import Belief  # noqa: E402
from sh_opt.hunt import found_masks  # noqa: E402
from sh_opt.policies import get  # noqa: E402
from sh_opt.simulate import sample_arrangements  # noqa: E402

fam, seed, hunts = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
inst = inst_of(fam)
pol = get("mcts", n_simulations=200)
pol.prepare(inst)
rows = []  # (p_any, empty, travel, unfound before)
total = 0.0
for arr in sample_arrangements(inst, hunts, seed):
    fm = found_masks(inst, tuple(int(j) for j in arr))
    b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
    while not b.done:
        a = pol.choose(b)
        e = float(inst.cost[b.node, a])
        nb = b.observe_mask(a, fm.get(a, 0))
        rows.append((float(b.p_any[a]), len(nb.unfound) == len(b.unfound), e, len(b.unfound)))
        total += e
        b = nb
r = np.array(rows)
print(f"{fam} seed {seed} x {hunts}: {len(r)} visits, mean cost {total / hunts:.1f}; empty "
      f"{int(r[:, 1].sum())} visits, {r[r[:, 1] == 1, 2].sum() / total:.1%} of the travel")
print("| p_any when chosen | visits | empty | share empty | travel share (all) | travel share "
      "(empty) |\n|---|---:|---:|---:|---:|---:|")
for lo, hi in [(0, 0.2), (0.2, 0.4), (0.4, 0.6), (0.6, 0.8), (0.8, 0.999999), (0.999999, 1.01)]:
    m = (r[:, 0] >= lo) & (r[:, 0] < hi)
    emp = m & (r[:, 1] == 1)
    print(f"| [{lo:.1f}, {min(hi, 1):.1f}) | {int(m.sum())} | {int(emp.sum())} | "
          f"{emp.sum() / max(m.sum(), 1):.0%} | {r[m, 2].sum() / total:.1%} | "
          f"{r[emp, 2].sum() / total:.1%} |")
print(f"expected empty visits (sum of 1 - p_any): {np.sum(1 - r[:, 0]):.1f}; seen "
      f"{int(r[:, 1].sum())}")
