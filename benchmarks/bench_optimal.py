"""Benchmark of the Bayes-optimal solver (``sh_opt.solve``) against a plain memoised DP.

Families (generated with :func:`sh_opt.generate`, seeds 0, 1, ...):

``paper-10``
    the paper's rules at 10 nodes (4 objects, 1-3 locations each, locations may coincide);
``worst-12``
    4 objects x 3 distinct locations (12 support nodes, start excluded): the worst paper case;
``k6x3``, ``k8x3``
    6 and 8 objects x 3 distinct locations (18 and 24 support nodes), with a time limit.

The baseline is a straightforward memoised Python DP over :class:`~sh_opt.belief.Belief`
states (no bounds), measured in the same run on the same instances. Each family runs in its
own process so that its peak resident memory (``ru_maxrss``) is its own.

Usage::

    .venv/bin/python benchmarks/bench_optimal.py            # all families, 60 s limits
    .venv/bin/python benchmarks/bench_optimal.py --quick    # fewer instances
    .venv/bin/python benchmarks/bench_optimal.py --family k8x3 --time-limit 600 --seeds 1 \
        --max-memory-gb 4
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time

import sh_opt
from sh_opt.belief import Belief, outcome_distribution

FAMILIES = {
    # name: (generate kwargs, default seeds, baseline seeds, time limit)
    "paper-10": (dict(n_nodes=10, n_objects=4), 20, 5, None),
    "worst-12": (dict(n_nodes=13, n_objects=4, min_locations=3, max_locations=3,
                      exclude_start=True, disjoint=True), 10, 2, None),
    "k6x3": (dict(n_nodes=19, n_objects=6, min_locations=3, max_locations=3,
                  exclude_start=True, disjoint=True), 3, 0, 60.0),
    "k8x3": (dict(n_nodes=25, n_objects=8, min_locations=3, max_locations=3,
                  exclude_start=True, disjoint=True), 1, 0, 60.0),
}


def memoised_dp(inst: sh_opt.Instance) -> tuple[float, int]:
    """The baseline: optimal value by a plain memoised recursion over Belief states."""
    memo: dict[tuple[int, int, int], float] = {}

    def value(b: Belief) -> float:
        if b.done:
            return 0.0
        v = memo.get(b.key)
        if v is None:
            v = min(
                inst.cost[b.node, m]
                + sum(p * value(b.observe_mask(int(m), f))
                      for p, f in outcome_distribution(b, int(m)))
                for m in b.candidates
            )
            memo[b.key] = v
        return v

    b0 = Belief.prior(inst)
    total = sum(p * value(b0.observe_mask(inst.start, f))
                for p, f in outcome_distribution(b0, inst.start))
    return total, len(memo)


def run_family(name: str, seeds: int, base_seeds: int, time_limit: float | None,
               max_memory_bytes: int = 2 << 30) -> dict:
    """Solve ``seeds`` instances of a family (and the baseline on the first ``base_seeds``)."""
    kwargs = FAMILIES[name][0]
    t0 = time.perf_counter()
    sh_opt.solve(sh_opt.generate(4, n_objects=2, seed=0))  # loads the compiled kernel
    load_s = time.perf_counter() - t0
    rows = []
    for seed in range(seeds):
        inst = sh_opt.generate(seed=seed, **kwargs)
        res = sh_opt.solve(inst, time_limit=time_limit, max_memory_bytes=max_memory_bytes)
        row = dict(seed=seed, support=len(inst.support), status=res.status.value,
                   value=res.value, lower=res.lower_bound, gap=res.gap,
                   time_s=res.runtime_s, states=res.states_expanded,
                   stored=res.states_stored, solver_bytes=res.peak_memory_bytes,
                   incumbent=res.incumbent)
        if seed < base_seeds:
            t = time.perf_counter()
            ref, n = memoised_dp(inst)
            row.update(base_s=time.perf_counter() - t, base_states=n,
                       agree=bool(abs(ref - res.value) <= 1e-9 * max(1.0, ref)))
        rows.append(row)
    return dict(family=name, load_s=load_s, rows=rows,
                maxrss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def _median(rows: list[dict], key: str) -> float:
    vals = [r[key] for r in rows if key in r]
    return statistics.median(vals) if vals else float("nan")


def table(results: list[dict]) -> str:
    """The Markdown table of medians."""
    head = ("| family | median support | n | solved | median time (s) | max time (s) |"
            " median states | max gap | baseline median (s) | baseline states | speed-up |"
            " peak RSS (MB) | solver arrays (MB) |")
    lines = [head, "|" + "---|" * 13]
    for r in results:
        rows = r["rows"]
        solved = sum(x["status"] == "optimal" for x in rows)
        base = _median(rows, "base_s")
        speed = base / _median([x for x in rows if "base_s" in x], "time_s") if base == base \
            else float("nan")
        lines.append(
            f"| {r['family']} | {_median(rows, 'support'):.0f} | {len(rows)} | "
            f"{solved}/{len(rows)} | "
            f"{_median(rows, 'time_s'):.4f} | {max(x['time_s'] for x in rows):.3f} | "
            f"{_median(rows, 'states'):.0f} | {100 * max(x['gap'] for x in rows):.2f}% | "
            f"{base:.3f} | {_median(rows, 'base_states'):.0f} | {speed:.0f}x | "
            f"{r['maxrss_bytes'] / 2**20:.0f} | "
            f"{max(x['solver_bytes'] for x in rows) / 2**20:.1f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=list(FAMILIES), action="append")
    ap.add_argument("--seeds", type=int, help="instances per family (default: per family)")
    ap.add_argument("--baseline-seeds", type=int)
    ap.add_argument("--time-limit", type=float, help="override the families' time limits")
    ap.add_argument("--quick", action="store_true", help="a third of the instances")
    ap.add_argument("--max-memory-gb", type=float, default=2.0,
                    help="memo table limit passed to solve (default 2)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    names = args.family or list(FAMILIES)
    if args.child:
        (name,) = names
        _, seeds, base, limit = FAMILIES[name]
        seeds = args.seeds or (max(1, seeds // 3) if args.quick else seeds)
        base = min(seeds, base if args.baseline_seeds is None else args.baseline_seeds)
        limit = args.time_limit if args.time_limit is not None else limit
        mem = int(args.max_memory_gb * 2**30)
        print(json.dumps(run_family(name, seeds, base, limit, mem)))
        return 0
    results = []
    for name in names:
        cmd = [sys.executable, __file__, "--child", "--family", name]
        for flag, val in (("--seeds", args.seeds), ("--baseline-seeds", args.baseline_seeds),
                          ("--time-limit", args.time_limit),
                          ("--max-memory-gb", args.max_memory_gb)):
            if val is not None:
                cmd += [flag, str(val)]
        if args.quick:
            cmd.append("--quick")
        out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
        res = json.loads(out.strip().splitlines()[-1])
        results.append(res)
        for row in res["rows"]:
            print(f"  {name} seed {row['seed']}: {row['status']} value {row['value']:.6g} "
                  f"lower {row['lower']:.6g} gap {100 * row['gap']:.2f}% "
                  f"{row['time_s']:.4f} s {row['states']} states"
                  + (f"; baseline {row['base_s']:.3f} s {row['base_states']} states, "
                     f"agree={row['agree']}" if "base_s" in row else ""), flush=True)
    print()
    print(table(results))
    print(f"\n(kernel load from numba's cache: {results[0]['load_s']:.2f} s per process)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
