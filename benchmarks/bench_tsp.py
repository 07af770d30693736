"""Benchmark of the path solvers under the bounding policies; prints Markdown tables.

1. Held–Karp open path against the brute-force permutation baseline, same instances, same run.
2. OR-Tools (guided local search) time and quality at 20, 50 and 100 nodes: ratio to the
   exact optimum (20 nodes, Held–Karp) or to the best path found by any run including a long
   reference run, and to the minimum-spanning-tree lower bound (an open path is a spanning tree).
3. Covering DP (offline optimum of one arrangement) against its brute-force baseline.

Each cell is the median of ``--repeats`` runs on different seeded random Euclidean instances
(uniform in the unit square, start = node 0).

Usage::

    .venv/bin/python benchmarks/bench_tsp.py            # full tables (about 3 minutes)
    .venv/bin/python benchmarks/bench_tsp.py --quick    # smaller sizes, for a smoke test
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from scipy.sparse.csgraph import minimum_spanning_tree

from sh_opt.routing import (
    brute_force_covering_path,
    brute_force_path,
    covering_path,
    held_karp_path,
    ortools_path,
)


def points(n: int, seed: int) -> np.ndarray:
    """Euclidean cost matrix of ``n`` uniform points in the unit square."""
    xy = np.random.default_rng(seed).random((n, 2))
    return np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return time.perf_counter() - t0, out


def fmt_s(t: float | None) -> str:
    if t is None:
        return "—"
    return f"{t * 1e3:.2f} ms" if t < 1 else f"{t:.2f} s"


def bench_held_karp(sizes: list[int], brute_max: int, repeats: int) -> None:
    print("### Held–Karp open path vs brute force (nodes to visit, start excluded)\n")
    print("| nodes | Held–Karp | brute force | speed-up | same cost |")
    print("|---:|---:|---:|---:|:--:|")
    for m in sizes:
        hk, bf, same = [], [], True
        for r in range(repeats):
            c = points(m + 1, seed=1000 * m + r)
            t, res = timed(held_karp_path, c, 0, range(1, m + 1))
            hk.append(t)
            if m <= brute_max:
                tb, ref = timed(brute_force_path, c, 0, range(1, m + 1))
                bf.append(tb)
                same &= abs(ref.cost - res.cost) <= 1e-9 * max(1.0, ref.cost)
        h = statistics.median(hk)
        b = statistics.median(bf) if bf else None
        speed = (f"{b / h:,.0f}x" if b / h >= 10 else f"{b / h:.1f}x") if b else "—"
        print(f"| {m} | {fmt_s(h)} | {fmt_s(b)} | {speed} | {'yes' if bf and same else '—'} |")
    print()


def mst_bound(c: np.ndarray) -> float:
    """Weight of a minimum spanning tree: a lower bound on any open path through all nodes."""
    return float(minimum_spanning_tree(c).sum())


def bench_ortools(sizes: list[int], settings: list[tuple[str, dict]], ref_limit: float,
                  repeats: int, exact_max: int) -> None:
    print("### OR-Tools open path (guided local search)\n")
    print("| nodes | stop | wall time | cost / best known | cost / MST bound | best known is |")
    print("|---:|:--|---:|---:|---:|:--|")
    for n in sizes:
        runs: dict[str, list[tuple[float, float, float]]] = {lab: [] for lab, _ in settings}
        best_kind = (
            "optimum (Held–Karp)" if n - 1 <= exact_max
            else f"best of all runs ({ref_limit:g} s ref.)"
        )
        for r in range(repeats):
            c = points(n, seed=7000 + 10 * n + r)
            got = {}
            for label, kw in settings:
                got[label] = timed(ortools_path, c, 0, range(1, n), **kw)
            if n - 1 <= exact_max:
                best = held_karp_path(c, 0, range(1, n)).cost
            else:
                ref = ortools_path(c, 0, range(1, n), time_limit_s=ref_limit).cost
                best = min(ref, *(res.cost for _, res in got.values()))
            lb = mst_bound(c)
            for label, (t, res) in got.items():
                runs[label].append((t, res.cost / best, res.cost / lb))
        for label, _ in settings:
            wall = statistics.median(t for t, _, _ in runs[label])
            q = statistics.median(a for _, a, _ in runs[label])
            g = statistics.median(b for _, _, b in runs[label])
            print(f"| {n} | {label} | {fmt_s(wall)} | {q:.4f} | {g:.3f} | {best_kind} |")
    print()


def bench_covering(groups: list[int], brute_max: int, repeats: int, n_nodes: int = 40) -> None:
    print(f"### Covering DP (offline optimum of one arrangement; {n_nodes} nodes, "
          "each object visible from 1-3 nodes)\n")
    print("| objects | candidates | covering DP | brute force | same cost |")
    print("|---:|---:|---:|---:|:--:|")
    for k in groups:
        dp, bf, cand, same = [], [], [], True
        for r in range(repeats):
            rng = np.random.default_rng(500 + 10 * k + r)
            c = points(n_nodes, seed=900 + 10 * k + r)
            gs = [set(rng.choice(np.arange(1, n_nodes), size=rng.integers(1, 4), replace=False)
                      .tolist()) for _ in range(k)]
            cand.append(len(set().union(*gs)))
            t, res = timed(covering_path, c, 0, gs)
            dp.append(t)
            if cand[-1] <= brute_max:
                tb, ref = timed(brute_force_covering_path, c, 0, gs)
                bf.append(tb)
                same &= abs(ref.cost - res.cost) <= 1e-9 * max(1.0, ref.cost)
        b = statistics.median(bf) if len(bf) == repeats else None
        print(f"| {k} | {statistics.median(cand):g} | {fmt_s(statistics.median(dp))} | "
              f"{fmt_s(b)} | {'yes' if b is not None and same else '—'} |")
    print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="small sizes only (smoke test)")
    ap.add_argument("--repeats", type=int, default=None, help="runs per cell (median)")
    args = ap.parse_args()
    if args.quick:
        rep = args.repeats or 3
        bench_held_karp([4, 6, 8, 10, 12], brute_max=7, repeats=rep)
        bench_ortools([20], [("0.1 s", {"time_limit_s": 0.1})], ref_limit=0.5, repeats=rep,
                      exact_max=19)
        bench_covering([2, 4, 8], brute_max=6, repeats=rep)
        return
    rep = args.repeats or 5
    bench_held_karp([4, 6, 8, 9, 10, 12, 14, 15, 16, 17, 18, 19, 20], brute_max=9, repeats=rep)
    settings = [(f"{t:g} s", {"time_limit_s": t}) for t in (0.1, 1.0, 3.0)]
    settings.append(("200 solutions", {"time_limit_s": 60.0, "solution_limit": 200}))
    bench_ortools([20, 50, 100], settings, ref_limit=10.0, repeats=3, exact_max=19)
    bench_covering([2, 3, 4, 6, 8, 10, 12, 14, 16], brute_max=8, repeats=rep)


if __name__ == "__main__":
    main()
