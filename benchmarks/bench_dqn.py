"""Benchmark: the paper's ten-environment DQN experiment, in small.

    .venv/bin/python benchmarks/bench_dqn.py [--epochs 40] [--runs 5] [--quick] [FILE ...]

On paper-rule 8-node instances (default: ``instances/generated/paper-n08-s{0..4}.json``) the
two DQN variants are trained once each with the paper's budget (40 epochs x 2000 steps, batch
64, buffer 20000, 200 test episodes; ``--epochs`` or ``--quick`` for less) and compared, by
the EXACT expected travel cost (``sh_opt.evaluate``, no sampling), with prob-prox,
bayes-open-loop, the Bayes-optimal policy and the offline optimum (the perfect-information
bound); ``ratio`` is the cost divided by the offline optimum, as in the paper's Fig. 5.

Columns: training wall time (one training per instance and variant, seed 0), exact expected
cost and ratio to offline per policy, and decision latency: every decision of the hunts of 50
sampled arrangements, each on a fresh belief (so the belief's caches are filled inside the
timing, as in a real hunt), mean per decision, median over ``--runs`` runs; the baselines are
timed the same way in the same run.
"""

from __future__ import annotations

import argparse
import glob
import platform
import statistics
import time

import numpy as np

import sh_opt
from sh_opt import Belief, run_hunt
from sh_opt.hunt import found_at
from sh_opt.policies import get
from sh_opt.simulate import sample_arrangements

BASELINES = ("prob-prox", "bayes-open-loop", "optimal")
DQNS = ("dqn", "dqn-nomap")


def latency(inst, pol, runs, n_arr=50):
    """Median over runs of the mean decision time (seconds) of a prepared policy."""
    hunts = []
    for a in sample_arrangements(inst, n_arr, 1):
        path = run_hunt(inst, pol, tuple(a)).path
        hunts.append([(n, found_at(inst, tuple(a), n)) for n in path])
    means = []
    for _ in range(runs):
        times = []
        for steps in hunts:
            b = Belief.prior(inst)
            for i, (node, mask) in enumerate(steps):
                b = b.observe_mask(node, mask)
                if i + 1 == len(steps):
                    break
                fresh = Belief.prior(inst)
                for n, m in steps[: i + 1]:
                    fresh = fresh.observe_mask(n, m)
                t0 = time.perf_counter()
                pol.choose(fresh)
                times.append(time.perf_counter() - t0)
        means.append(statistics.fmean(times))
    return statistics.median(means)


def bench_instance(path, epochs, steps, tests, runs):
    inst = sh_opt.read(path)
    off = sh_opt.evaluate(inst, "offline-optimal").expected_cost
    rows = []
    for name in (*DQNS, *BASELINES):
        settings = {"epochs": epochs, "steps_per_epoch": steps, "test_episodes": tests}
        pol = get(name, **settings) if name in DQNS else get(name)
        t0 = time.perf_counter()
        pol.prepare(inst)
        prep = time.perf_counter() - t0
        cost = sh_opt.evaluate(inst, pol).expected_cost  # prepares again; same seed, same net
        rows.append((name, prep, cost, cost / off, latency(inst, pol, runs)))
        print(f"  {inst.name:<14} {name:<16} prepare {prep:8.2f} s  cost {cost:9.2f}  "
              f"ratio {cost / off:6.4f}  decision {rows[-1][4] * 1e6:8.1f} us", flush=True)
    rows.append(("offline-optimal", float("nan"), off, 1.0, float("nan")))
    return inst.name, rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="*")
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--steps", type=int, default=2000, help="steps per epoch")
    ap.add_argument("--tests", type=int, default=200, help="test episodes per epoch")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="4 epochs, 2 instances, 3 runs")
    args = ap.parse_args()
    files = args.files or sorted(glob.glob("instances/generated/paper-n08-s*.json"))
    if args.quick:
        args.epochs, args.runs, files = 4, 3, files[:2]
    import torch

    print(f"# bench_dqn: {platform.processor() or platform.machine()}, torch {torch.__version__}, "
          f"{args.epochs} epochs x {args.steps} steps, {args.tests} test episodes, seed 0")
    results = [bench_instance(f, args.epochs, args.steps, args.tests, args.runs) for f in files]
    names = [r[0] for r in results[0][1]]
    print("\n| instance | " + " | ".join(names) + " |")
    print("|---" * (len(names) + 1) + "|")
    for inst, rows in results:
        cells = [f"{c:.1f} ({r:.3f})" for _, _, c, r, _ in rows]
        print(f"| {inst} | " + " | ".join(cells) + " |")
    ratio = [[rows[i][3] for _, rows in results] for i in range(len(names))]
    print("| mean ratio to offline | " + " | ".join(f"{np.mean(r):.4f}" for r in ratio) + " |")
    print("\n| policy | prepare (training) s, median | decision latency us, median |")
    print("|---|---|---|")
    for i, name in enumerate(names[:-1]):
        prep = statistics.median(rows[i][1] for _, rows in results)
        lat = statistics.median(rows[i][4] for _, rows in results)
        print(f"| {name} | {prep:.2f} | {lat * 1e6:.1f} |")


if __name__ == "__main__":
    main()
