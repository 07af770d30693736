"""Benchmark: policies on large converted hunts next to the perfect-information lower bound.

    .venv/bin/python benchmarks/bench_tpp_hunts.py [--hunts 20] [--seed 0] [--lb-time-limit 60]
        [--sizes 50x10 50x50 100x50 100x100 150x100 250x200]

Each size ``NxK`` is a hunt of ``N`` nodes and ``K`` objects converted with the default rule
(3 cheapest markets, price softmax, beta 1): from the shared TPPLIB file with ``N`` nodes
(a seeded sample of ``K`` products when the file has more), else from
:func:`sh_opt.tpp.random_tpp` (our TPPLIB-like generator, seed 0). For each size it prints

* one row per policy (proximity, probability, prob-prox, salesman; ``sh_opt.simulate``, the
  same ``--hunts`` arrangements for all): Monte-Carlo mean cost, gap to the lower bound,
  per-decision latency (``decision_time_s`` summed over hunts / moves), prepare time;
* the lower bound: the mean over the same arrangements of the offline covering-path optimum
  (:func:`sh_opt.tpp.covering_path`, exact unless the per-arrangement time limit is hit, in
  which case its certified lower bound is used and the row says so), with the median and
  maximum time per arrangement; where the covering DP of :mod:`sh_opt.routing` fits, its
  median time on the same arrangements is printed as the baseline.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import sh_opt
from sh_opt.policies import get
from sh_opt.routing import covering_path as dp_covering_path
from sh_opt.routing import covering_states
from sh_opt.routing.covering import arrangement_groups
from sh_opt.simulate import sample_arrangements
from sh_opt.tpp import covering_path, random_tpp, read_tpp, to_hunt

SHARED = Path("/work/shared/tpplib")
FILES = {50: "EEuclideo.50.50.1.tpp", 100: "EEuclideo.100.100.1.tpp"}
POLICIES = ["proximity", "probability", "prob-prox", "salesman"]


def tpp_file(name: str | Path) -> Path:
    """A TPPLIB file by path, or by name in the shared TPPLIB folder or its ``bench/``."""
    p = Path(name)
    for cand in (p, SHARED / p, SHARED / "bench" / p):
        if cand.is_file():
            return cand
    raise FileNotFoundError(f"TPPLIB file {str(name)!r} not found (looked as given, in "
                            f"{SHARED} and in {SHARED / 'bench'})")


def make_hunt(n: int, k: int, file: str | Path | None = None) -> sh_opt.Instance:
    """The converted hunt of size ``n`` nodes x ``k`` objects (see the module docstring).

    ``file`` names the TPPLIB file to convert instead of the default one of ``n`` nodes
    (:func:`tpp_file`: a path, or a name in the shared TPPLIB folder or its ``bench/``),
    e.g. ``make_hunt(100, 100, "EEuclideo.100.100.2.tpp")``; the same conversion rule.
    """
    if file is not None:
        tpp = read_tpp(tpp_file(file))
    elif n in FILES and (SHARED / FILES[n]).exists():
        tpp = read_tpp(SHARED / FILES[n])
    else:
        tpp = random_tpp(n, k, seed=0)
    return to_hunt(tpp, products=k if k < tpp.n_products else None, seed=0)


def lower_bound(hunt, arrangements, time_limit):
    """Per-arrangement covering optimum: (bounds, costs, times, # at time limit, dp times)."""
    lbs, costs, times, dp_times, n_limit = [], [], [], [], 0
    for arr in arrangements:
        groups = arrangement_groups(hunt, tuple(int(j) for j in arr))
        t0 = time.perf_counter()
        res = covering_path(hunt.cost, hunt.start, groups, time_limit=time_limit)
        times.append(time.perf_counter() - t0)
        lbs.append(res.lower_bound)
        costs.append(res.cost)
        n_limit += not res.optimal
        k = sum(hunt.start not in g for g in groups)
        if covering_states(k, len(set().union(*groups))) <= 1 << 22:
            t0 = time.perf_counter()
            dp = dp_covering_path(hunt.cost, hunt.start, groups, method="dp")
            dp_times.append(time.perf_counter() - t0)
            assert abs(dp.cost - res.cost) < 1e-6 or not res.optimal, (dp.cost, res.cost)
    return np.array(lbs), np.array(costs), times, n_limit, dp_times


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--hunts", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--lb-time-limit", type=float, default=60.0)
    ap.add_argument("--sizes", nargs="+", default=["50x10", "50x50", "100x50", "100x100",
                                                   "150x100", "250x200"])
    args = ap.parse_args(argv)
    print("| nodes x objects | support | policy | mean cost | gap to LB | per-decision "
          "latency (ms) | prepare (s) |")
    print("|---|---|---|---|---|---|---|")
    lb_rows = []
    for size in args.sizes:
        n, k = (int(v) for v in size.split("x"))
        hunt = make_hunt(n, k)
        arrs = sample_arrangements(hunt, args.hunts, args.seed)
        lbs, costs, times, n_limit, dp_times = lower_bound(hunt, arrs, args.lb_time_limit)
        lb = float(lbs.mean())
        for name in POLICIES:
            pol = get(name)
            t0 = time.perf_counter()
            pol.prepare(hunt)
            prep = time.perf_counter() - t0
            df = sh_opt.simulate(hunt, [pol], n_hunts=args.hunts, seed=args.seed)
            mean = float(df.cost.mean())
            lat = 1e3 * float(df.decision_time_s.sum()) / max(1, int(df.visits.sum()))
            print(f"| {n} x {hunt.n_objects} | {len(hunt.support)} | {name} | {mean:.1f} | "
                  f"{(mean - lb) / lb:.1%} | {lat:.3f} | {prep:.2f} |", flush=True)
        lb_rows.append((n, hunt.n_objects, lb, float(costs.mean()), n_limit,
                        statistics.median(times), max(times),
                        statistics.median(dp_times) if dp_times else None, len(dp_times)))
    print()
    print("| nodes x objects | LB (mean offline optimum) | exact | LB time per arrangement: "
          "median (s) | max (s) | covering DP median (s) [arrangements] |")
    print("|---|---|---|---|---|---|")
    for n, k, lb, cost, n_limit, med, mx, dp, ndp in lb_rows:
        dp_txt = f"{dp:.3f} [{ndp}]" if dp is not None else "too big"
        exact = "yes" if not n_limit else (
            f"certified: {n_limit}/{args.hunts} at the time limit, mean route {cost:.1f}")
        print(f"| {n} x {k} | {lb:.1f} | {exact} | {med:.2f} | {mx:.2f} | {dp_txt} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
