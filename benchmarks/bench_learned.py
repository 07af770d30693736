"""Benchmark of the ``learned`` policy on instances it was never trained on.

The shipped weights were trained on ``generate(n, seed=1_000_000 * (seed + 1) + i)`` (see
:func:`sh_opt.rl.imitation.training_instances`); every instance here has a seed below 1,000,000
(``--seed0``, default 500, and up), so none is a training instance.

Families (``sh_opt.generate``):

``paper-8``, ``paper-10``, ``paper-15``, ``paper-20``
    the paper's rule (4 objects, 1-3 locations each) at 8, 10, 15 and 20 nodes;
``k6x3``
    6 objects x 3 distinct places (18 support nodes, start excluded, 19 nodes): more objects
    than any training instance, a test of generalisation;
``k8x3`` (on request, ``--families k8x3``)
    8 objects x 3 places (24 support nodes): beyond ``bayes-open-loop``'s limit of 20
    candidates (shown as nan) and beyond a proof of the optimum in seconds (the ratio is then
    to the solver's time-limited policy).

For every instance: the exact expected cost (:func:`sh_opt.evaluate`) of each policy, as a
ratio to the Bayes optimum (:func:`sh_opt.solve`, status shown; where it stops at its time
limit, the ratio is to its best policy and its lower bound is shown), and the median time per
decision over the beliefs the policy meets on its own hunts (warm: every policy is prepared
on another instance before timing, so compile time of numba kernels is excluded, and the
timed policy object is fresh, so no decision is a memo hit); ``prepare`` time is not in it.

Usage::

    .venv/bin/python benchmarks/bench_learned.py               # 10 instances per family
    .venv/bin/python benchmarks/bench_learned.py --count 3 --k6x3-time-limit 20
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

import sh_opt
from sh_opt.errors import PolicyError
from sh_opt.hunt import found_masks
from sh_opt.policies import available, get

FAMILIES = {
    "paper-8": dict(n_nodes=8),
    "paper-10": dict(n_nodes=10),
    "paper-15": dict(n_nodes=15),
    "paper-20": dict(n_nodes=20),
    "k6x3": dict(n_nodes=19, n_objects=6, min_locations=3, max_locations=3,
                 exclude_start=True, disjoint=True),
    "k8x3": dict(n_nodes=25, n_objects=8, min_locations=3, max_locations=3,
                 exclude_start=True, disjoint=True),
}
DEFAULT_FAMILIES = ["paper-8", "paper-10", "paper-15", "paper-20", "k6x3"]
BASELINES = ["prob-prox", "salesman", "bayes-open-loop", "rollout", "salesman-replan"]


def decision_times(inst: sh_opt.Instance, pol, n_hunts: int = 20, seed: int = 0) -> list[float]:
    """Seconds per ``choose`` call over the beliefs of ``n_hunts`` sampled hunts."""
    from sh_opt.belief import Belief
    from sh_opt.simulate import sample_arrangements

    times = []
    for arr in sample_arrangements(inst, n_hunts, seed).tolist():
        masks = found_masks(inst, arr)
        b = Belief.prior(inst).observe_mask(inst.start, masks.get(inst.start, 0))
        while not b.done:
            t = time.perf_counter()
            a = pol.choose(b)
            times.append(time.perf_counter() - t)
            b = b.observe_mask(a, masks.get(a, 0))
    return times


def run(count: int, seed0: int, k6x3_limit: float, paper_limit: float,
        families: list[str]) -> list[dict]:
    names = ["learned"] + [n for n in BASELINES if n in available(include_reference=True)]
    rows = []
    for fam in families:
        kw = FAMILIES[fam]
        limit = k6x3_limit if fam.startswith("k") else paper_limit
        for s in range(seed0, seed0 + count):
            inst = sh_opt.generate(seed=s, **kw)
            res = sh_opt.solve(inst, limit)
            row = {"family": fam, "seed": s, "status": res.status.value,
                   "optimum": res.expected_cost, "lower_bound": res.lower_bound,
                   "solve_s": res.runtime_s}
            warm = sh_opt.generate(seed=999_999, **kw)
            for name in names:
                try:
                    row[name] = sh_opt.evaluate(inst, name, distribution=False).expected_cost
                except PolicyError:  # e.g. bayes-open-loop past its candidate limit
                    row[name], row[name + "_ms"] = math.nan, math.nan
                    continue
                # timing on a fresh policy object, warmed up (compiled) on another instance,
                # so no decision is a memo hit of the evaluation above
                pol = get(name)
                pol.prepare(warm, np.random.default_rng(0))
                decision_times(warm, pol, 2)
                pol = get(name)
                t = time.perf_counter()
                pol.prepare(inst, np.random.default_rng(0))
                row[name + "_prep_s"] = time.perf_counter() - t
                row[name + "_ms"] = 1e3 * statistics.median(decision_times(inst, pol, seed=1))
            rows.append(row)
            print(f"  {fam} seed {s}: {res.status.value}, "
                  + ", ".join(f"{n} {row[n] / res.expected_cost:.4f}" for n in names), flush=True)
    return rows


def table(rows: list[dict]) -> str:
    names = [k for k in rows[0] if k + "_ms" in rows[0]]
    head = ("| family | n | optimum proved | solve s | " + " | ".join(f"{n} / opt" for n in names)
            + " | " + " | ".join(f"{n} ms" for n in names) + " |")
    lines = [head, "|" + "---|" * (4 + 2 * len(names))]
    for fam in dict.fromkeys(r["family"] for r in rows):
        rs = [r for r in rows if r["family"] == fam]
        proved = sum(r["status"] == "optimal" for r in rs)
        ratios = []
        for n in names:
            q = [r[n] / r["optimum"] for r in rs]
            ratios.append(f"{statistics.mean(q):.4f} (max {max(q):.3f})")
        ms = [f"{statistics.median([r[n + '_ms'] for r in rs]):.3g}" for n in names]
        solve_s = statistics.median(r["solve_s"] for r in rs)
        lines.append(f"| {fam} | {len(rs)} | {proved}/{len(rs)} | {solve_s:.3g} | "
                     + " | ".join(ratios)
                     + " | " + " | ".join(ms) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--count", type=int, default=10, help="instances per family")
    ap.add_argument("--seed0", type=int, default=500, help="first seed (unseen: < 1e6)")
    ap.add_argument("--paper-time-limit", type=float, default=30.0)
    ap.add_argument("--k6x3-time-limit", type=float, default=30.0,
                    help="solver time limit of the k6x3 and k8x3 families")
    ap.add_argument("--families", nargs="+", default=DEFAULT_FAMILIES, choices=list(FAMILIES))
    args = ap.parse_args()
    if args.seed0 + args.count > 1_000_000:
        raise SystemExit("seeds must stay below 1,000,000 (the training seeds start there)")
    t0 = time.perf_counter()
    sh_opt.solve(sh_opt.generate(4, n_objects=2, seed=0))  # compile the solver's kernels
    print(f"load {os.getloadavg()[0]:.1f}; solver compiled in {time.perf_counter() - t0:.1f} s")
    rows = run(args.count, args.seed0, args.k6x3_time_limit, args.paper_time_limit,
               args.families)
    print()
    print("mean (max) exact expected cost / Bayes optimum (or the solver's best policy where "
          "it is not proved); median ms per decision")
    print(table(rows))
    print(f"load at the end {os.getloadavg()[0]:.1f}; total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
