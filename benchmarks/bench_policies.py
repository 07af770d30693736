"""Benchmark: heuristic decision latency, and simulator throughput against the reference loop.

    .venv/bin/python benchmarks/bench_policies.py [--runs 5] [--quick]

Part 1, decision latency: for each heuristic on paper-rule instances (``sh_opt.generate``:
1-3 locations per object, flat Dirichlet, Euclidean square of side 100 n, start node 0) of
10, 100 and 1,000 nodes with 4 and 50 objects, the hunts of a few sampled arrangements are
replayed and every decision ``policy.choose(belief)`` is timed on a *fresh* belief (so the
belief's p_any is computed inside the timing, as in a real hunt); the belief update
``observe_mask`` is timed separately. Per run: mean over the decisions; printed: the median
of the runs. Target: <= 1 ms per decision at 1,000 nodes and 50 objects.

Part 2, throughput: hunts per second of ``sh_opt.simulate`` (sampling, memoised hunts and the
DataFrame included) for each heuristic on five paper-rule 10-node instances, against the
un-memoised reference loop ``sh_opt.run_hunt`` on the same arrangements, measured in the same
run (the first rows are checked to agree). Median of the runs. Target: >= 20,000 hunts/s for
prob-prox.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time

import numpy as np

import sh_opt
from sh_opt import Belief, run_hunt
from sh_opt.hunt import found_at
from sh_opt.policies import get
from sh_opt.simulate import sample_arrangements

HEURISTICS = ("proximity", "probability", "prob-prox")


def hunt_steps(inst, pol, arr):
    """The (node, found-mask) observations of one hunt, start included."""
    rec = run_hunt(inst, pol, arr)
    return [(n, found_at(inst, arr, n)) for n in rec.path]


def latency(inst, name, runs, n_arr):
    """Median over runs of the mean decision time and of the mean update time (seconds)."""
    pol = get(name)
    pol.prepare(inst)
    hunts = [hunt_steps(inst, pol, tuple(a)) for a in sample_arrangements(inst, n_arr, 1)]
    dec_runs, upd_runs, n_dec = [], [], 0
    for _ in range(runs):
        dec, upd = [], []
        for steps in hunts:
            b = Belief.prior(inst)
            for i, (node, mask) in enumerate(steps):
                t0 = time.perf_counter()
                b = b.observe_mask(node, mask)
                upd.append(time.perf_counter() - t0)
                if i + 1 == len(steps):
                    break
                t0 = time.perf_counter()  # b was just built: its caches are empty
                pol.choose(b)
                dec.append(time.perf_counter() - t0)
        dec_runs.append(statistics.fmean(dec))
        upd_runs.append(statistics.fmean(upd))
        n_dec = len(dec)
    return statistics.median(dec_runs), statistics.median(upd_runs), n_dec


def throughput(insts, name, runs, n_hunts, n_ref):
    """Median hunts/s of simulate and of the run_hunt loop, over the same instances."""
    sim, ref = [], []
    for _ in range(runs):
        total = 0.0
        for i, inst in enumerate(insts):
            t0 = time.perf_counter()
            df = sh_opt.simulate(inst, name, n_hunts=n_hunts, seed=i)
            total += time.perf_counter() - t0
        sim.append(n_hunts * len(insts) / total)
        total = 0.0
        for i, inst in enumerate(insts):
            arr = sample_arrangements(inst, n_ref, i)
            pol = get(name)
            t0 = time.perf_counter()
            pol.prepare(inst)
            costs = [run_hunt(inst, pol, tuple(a)).cost for a in arr.tolist()]
            total += time.perf_counter() - t0
        ref.append(n_ref * len(insts) / total)
    # same arrangements, same costs (seed i gives the same first n_ref arrangements)
    assert np.array_equal(df.cost.to_numpy()[:n_ref], np.array(costs)), "simulate != run_hunt"
    return statistics.median(sim), statistics.median(ref)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5, help="repetitions (median reported)")
    ap.add_argument("--quick", action="store_true", help="fewer hunts, for a smoke test")
    args = ap.parse_args()
    n_arr = 2 if args.quick else 5
    print(f"# sh_opt {sh_opt.__version__}, Python {platform.python_version()}, "
          f"{platform.machine()}, median of {args.runs} runs\n")
    print("## Decision latency (paper-rule instances, fresh belief per decision)\n")
    print("| nodes | objects | policy | decision ms | belief update ms | decisions/run |")
    print("|---:|---:|---|---:|---:|---:|")
    for n in (10, 100, 1000):
        for k in (4, 50):
            inst = sh_opt.generate(n, k, seed=7)
            for name in HEURISTICS:
                d, u, m = latency(inst, name, args.runs, n_arr)
                print(f"| {n} | {k} | {name} | {d * 1e3:.3f} | {u * 1e3:.3f} | {m} |",
                      flush=True)
    n_hunts, n_ref = (2_000, 200) if args.quick else (20_000, 2_000)
    insts = [sh_opt.generate(10, 4, seed=s) for s in range(5)]
    print(f"\n## Simulator throughput (five paper-rule 10-node instances, 4 objects; "
          f"simulate: {n_hunts} hunts each, run_hunt: {n_ref} each)\n")
    print("| policy | simulate hunts/s | run_hunt hunts/s (baseline) | speed-up |")
    print("|---|---:|---:|---:|")
    for name in HEURISTICS:
        s, r = throughput(insts, name, args.runs, n_hunts, n_ref)
        print(f"| {name} | {s:,.0f} | {r:,.0f} | {s / r:.0f}x |", flush=True)


if __name__ == "__main__":
    main()
