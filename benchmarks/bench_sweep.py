"""Benchmark: wall time of the paper's whole size sweep, and the speed-up of ``--jobs 2``.

Run from the repository root::

    .venv/bin/python benchmarks/bench_sweep.py            # full sweep, 3 repeats (~5 min)
    .venv/bin/python benchmarks/bench_sweep.py --quick    # sizes 3-6, 10 trials, 1 repeat

What is timed (every number measured in this run; medians of ``--repeats`` runs):

1. the paper's sweep: graph sizes 3..10 x 100 paper-rule trials x every policy of the paper
   that sh_opt has plus ``optimal`` (offline-optimal, optimal, bayes-open-loop, prob-prox,
   proximity, probability, salesman), through :func:`sh_opt.solve_many` into a fresh Parquet
   results file (the store's journal and compactions included), exact expected costs
   (``method="auto"``), with ``jobs=1`` and ``jobs=2``; and the same with the paper's own
   procedure, 100 simulated hunts per trial (``method="monte-carlo"``);
2. ``bayes-open-loop`` alone on the paper's 9-node case: 80,000 simulated hunts (100 trials x
   800 hunts, :func:`sh_opt.simulate`, which decides each distinct belief state once and
   replays it), against the paper's estimate of about 8 days for its exhaustive Bayesian
   search.

The instance files are written once before the timing starts (``sh_opt.generate``, the same
seeds as ``sh-opt experiment paper-sizes``). Speed-ups are ``jobs=1`` time over ``jobs=2``
time, on whatever this machine shares with others at the moment: read them as measured, not
as a property of the code.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import sh_opt
from sh_opt.experiments._common import paper_policies
from sh_opt.experiments.paper_sizes import instance_seed, make_instances

PAPER_8_DAYS_S = 8 * 24 * 3600.0


def _timed_sweep(paths, policies, method: str, hunts: int, jobs: int, repeats: int) -> list[float]:
    times = []
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            df = sh_opt.solve_many(paths, policies, method=method, hunts=hunts, jobs=jobs,
                                   out=Path(tmp) / "results.parquet")
            times.append(time.perf_counter() - t0)
        failed = int((df.status == "failed").sum())
        if failed:
            raise SystemExit(f"{failed} rows failed in the {method} sweep")
    return times


def _bayes_80k(trials: int, hunts: int, seed: int) -> float:
    insts = [sh_opt.generate(9, seed=instance_seed(seed, 9, t)) for t in range(trials)]
    t0 = time.perf_counter()
    for i, inst in enumerate(insts):
        sh_opt.simulate(inst, ["bayes-open-loop"], n_hunts=hunts, seed=i)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="sizes 3-6, 10 trials, 1 repeat")
    ap.add_argument("--repeats", type=int, default=None, help="runs per configuration")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sizes = range(3, 7) if args.quick else range(3, 11)
    trials = 10 if args.quick else 100
    repeats = args.repeats or (1 if args.quick else 3)
    policies = paper_policies()
    folder = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    paths = make_instances(folder, sizes, trials, args.seed)
    n_rows = len(paths) * len(policies)
    print(f"sweep: sizes {sizes.start}-{sizes.stop - 1} x {trials} trials x {len(policies)} "
          f"policies = {n_rows} rows; {os.cpu_count()} CPUs; repeats {repeats}")
    print(f"policies: {', '.join(policies)}")
    print()
    # untimed warm-up: imports, compiled kernels, file caches (every timed run starts warm)
    _timed_sweep(paths[:: max(1, len(paths) // 20)], policies, "auto", 100, 1, 1)
    print("| configuration | jobs | median wall s | all runs s | speed-up vs jobs 1 |")
    print("| --- | --- | --- | --- | --- |")
    for label, method, hunts in (("exact expected costs (auto)", "auto", 100),
                                 ("Monte-Carlo, 100 hunts per trial", "monte-carlo", 100)):
        base = None
        for jobs in (1, 2):
            runs = _timed_sweep(paths, policies, method, hunts, jobs, repeats)
            med = statistics.median(runs)
            base = med if base is None else base
            print(f"| {label} | {jobs} | {med:.1f} | {', '.join(f'{t:.1f}' for t in runs)} | "
                  f"{base / med:.2f}x |", flush=True)
    bt, bh = (10, 800) if args.quick else (100, 800)
    b80 = _bayes_80k(bt, bh, args.seed)
    print()
    print("| bayes-open-loop, 9 nodes | hunts | wall s | paper's estimate | ratio |")
    print("| --- | --- | --- | --- | --- |")
    print(f"| {bt} trials x {bh} hunts (simulate) | {bt * bh} | {b80:.3f} | ~8 days "
          f"({PAPER_8_DAYS_S:.0f} s, 80,000 hunts) | {PAPER_8_DAYS_S / b80:.0f}x faster |")


if __name__ == "__main__":
    main()
