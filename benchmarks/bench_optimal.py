"""Benchmark of the Bayes-optimal solver (``sh_opt.solve``) against a baseline solver.

Families (generated with :func:`sh_opt.generate`, seeds 0, 1, ...; the ``hard-8x3-s*`` files
of ``instances/generated`` are seeds 0-2 of ``k8x3``):

``paper-10``
    the paper's rules at 10 nodes (4 objects, 1-3 locations each, locations may coincide);
``worst-12``
    4 objects x 3 distinct locations (12 support nodes, start excluded): the worst paper case;
``k6x3``, ``k8x3``, ``k10x3``
    6, 8 and 10 objects x 3 distinct locations (18, 24 and 30 support nodes), time limits
    60, 60 and 600 s.

The baseline is another checkout of sh_opt (``--base PATH``, e.g. the current main in a
temporary worktree: ``git worktree add --detach /tmp/exact-base main``), imported in its own
process through ``sys.path``, measured in the same run on the same instances. Each family and
each solver runs in its own process, so that its peak resident memory (``ru_maxrss``) is its
own; the numba kernels are loaded (compiled or from cache) before any timing.

Usage::

    .venv/bin/python benchmarks/bench_optimal.py --base /tmp/exact-base
    .venv/bin/python benchmarks/bench_optimal.py --base /tmp/exact-base --family k8x3 --seeds 6
    .venv/bin/python benchmarks/bench_optimal.py --family k10x3 --seeds 2   # no baseline
    # a 10 x 3 row and its baseline in two calls of about 10 minutes each (bench lock):
    .venv/bin/python benchmarks/bench_optimal.py --family k10x3 --seeds 1
    .venv/bin/python benchmarks/bench_optimal.py --family k10x3 --seeds 1 \
        --base /tmp/exact-base --solver base

``--solver base`` runs only the baseline (its numbers in the table's main columns).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import time

FAMILIES = {
    # name: (generate kwargs, default seeds, time limit)
    "paper-10": (dict(n_nodes=10, n_objects=4), 20, None),
    "worst-12": (dict(n_nodes=13, n_objects=4, min_locations=3, max_locations=3,
                      exclude_start=True, disjoint=True), 10, None),
    "k6x3": (dict(n_nodes=19, n_objects=6, min_locations=3, max_locations=3,
                  exclude_start=True, disjoint=True), 3, 60.0),
    "k8x3": (dict(n_nodes=25, n_objects=8, min_locations=3, max_locations=3,
                  exclude_start=True, disjoint=True), 3, 60.0),
    "k10x3": (dict(n_nodes=31, n_objects=10, min_locations=3, max_locations=3,
                   exclude_start=True, disjoint=True), 1, 600.0),
}


def run_family(name: str, seeds: list[int], time_limit: float | None,
               max_memory_bytes: int) -> dict:
    """Solve the family's instances with the ``sh_opt`` on ``sys.path``."""
    import sh_opt

    t0 = time.perf_counter()
    sh_opt.solve(sh_opt.generate(6, n_objects=3, seed=0))  # loads the compiled kernels
    load_s = time.perf_counter() - t0
    kwargs = FAMILIES[name][0]
    rows = []
    for seed in seeds:
        inst = sh_opt.generate(seed=seed, **kwargs)
        t, c = time.perf_counter(), time.process_time()
        res = sh_opt.solve(inst, time_limit=time_limit, max_memory_bytes=max_memory_bytes)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        cost = getattr(res, "expected_cost", None)
        if cost is None:  # the baseline's spelling
            cost = res.value
        rows.append(dict(seed=seed, support=len(inst.support), status=str(res.status.value),
                         expected_cost=float(cost), lower=float(res.lower_bound),
                         gap=float(res.gap), time_s=wall, cpu_s=cpu,
                         states=int(res.states_expanded),
                         solver_bytes=int(res.peak_memory_bytes),
                         table_k=int(getattr(res, "table_k", 0))))
    return dict(family=name, load_s=load_s, rows=rows, module=sh_opt.__file__,
                maxrss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def _median(vals: list[float]) -> float:
    return statistics.median(vals) if vals else float("nan")


def _summary(res: dict | None) -> dict:
    if res is None:
        return {}
    rows = res["rows"]
    return dict(
        n=len(rows), solved=sum(r["status"] == "optimal" for r in rows),
        median_time=_median([r["time_s"] for r in rows]),
        median_cpu=_median([r["cpu_s"] for r in rows]),
        max_time=max(r["time_s"] for r in rows), max_gap=max(r["gap"] for r in rows),
        median_states=_median([r["states"] for r in rows]),
        rss_mb=res["maxrss_bytes"] / 2**20,
        k=max(r["table_k"] for r in rows),
    )


def table(results: list[tuple[str, dict, dict | None]],
          limits: dict[str, float | None] | None = None) -> str:
    """The Markdown table: this solver against the baseline, family by family."""
    head = ("| family | support | limit (s) | n | solved | median time (s) | max time (s) |"
            " median CPU (s) | max gap | median states | tables k | peak RSS (MB) |"
            " baseline solved | baseline median (s) | baseline max gap | baseline RSS (MB) |")
    lines = [head, "|" + "---|" * 16]
    for name, new, base in results:
        a, b = _summary(new), _summary(base)
        limit = (limits or {}).get(name, FAMILIES[name][2])
        support = _median([r["support"] for r in new["rows"]])
        base_cols = (f"{b['solved']}/{b['n']} | {b['median_time']:.3g} | "
                     f"{100 * b['max_gap']:.2f}% | {b['rss_mb']:.0f}" if b else "- | - | - | -")
        lines.append(
            f"| {name} | {support:.0f} | {limit if limit else '-'} | {a['n']} | "
            f"{a['solved']}/{a['n']} | {a['median_time']:.3g} | {a['max_time']:.3g} | "
            f"{a['median_cpu']:.3g} | "
            f"{100 * a['max_gap']:.2f}% | {a['median_states']:.0f} | {a['k']} | "
            f"{a['rss_mb']:.0f} | {base_cols} |"
        )
    return "\n".join(lines)


def _child(name: str, seeds: list[int], limit, mem: int, base: str | None) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", "--family", name,
           "--seed-list", ",".join(map(str, seeds)), "--max-memory-gb", str(mem / 2**30)]
    if limit is not None:
        cmd += ["--time-limit", str(limit)]
    env = dict(os.environ)
    if base:
        env["PYTHONPATH"] = os.path.abspath(base)
        cmd.append("--is-base")
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env,
                         cwd="/tmp" if base else None).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--family", choices=list(FAMILIES), action="append")
    ap.add_argument("--seeds", type=int, help="instances per family (default: per family)")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--time-limit", type=float, help="override the families' time limits")
    ap.add_argument("--max-memory-gb", type=float, default=8.0,
                    help="memory limit passed to solve (default 8)")
    ap.add_argument("--base", metavar="PATH",
                    help="checkout of the baseline sh_opt (e.g. a worktree of main)")
    ap.add_argument("--solver", choices=["both", "new", "base"], default="both",
                    help="with --base: run both (default), only this checkout, or only the "
                         "baseline (to split a long family into two runs)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--is-base", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--seed-list", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    names = args.family or list(FAMILIES)
    mem = int(args.max_memory_gb * 2**30)
    if args.child:
        (name,) = names
        seeds = [int(s) for s in args.seed_list.split(",")]
        res = run_family(name, seeds, args.time_limit, mem)
        print(json.dumps(res))
        return 0
    print(f"load: {os.getloadavg()}", flush=True)
    results, limits = [], {}
    for name in names:
        _, n_seeds, limit = FAMILIES[name]
        n_seeds = args.seeds or n_seeds
        seeds = list(range(args.first_seed, args.first_seed + n_seeds))
        limit = args.time_limit if args.time_limit is not None else limit
        limits[name] = limit
        if args.solver == "base":
            if not args.base:
                raise SystemExit("--solver base needs --base PATH")
            new = _child(name, seeds, limit, mem, args.base)
            print(f"  (baseline only: {new['module']})", flush=True)
            results.append((name, new, None))
            for row in new["rows"]:
                print(f"  {name} seed {row['seed']}: baseline {row['status']} cost "
                      f"{row['expected_cost']:.6g} lower {row['lower']:.6g} gap "
                      f"{100 * row['gap']:.2f}% {row['time_s']:.3g} s (CPU {row['cpu_s']:.3g} s)",
                      flush=True)
            continue
        new = _child(name, seeds, limit, mem, None)
        base = (_child(name, seeds, limit, mem, args.base)
                if args.base and args.solver == "both" else None)
        if base is not None and os.path.dirname(base["module"]) == os.path.dirname(
                new["module"]):
            raise SystemExit("the baseline imported this checkout's sh_opt; check --base")
        results.append((name, new, base))
        for i, row in enumerate(new["rows"]):
            b = base["rows"][i] if base else None
            print(f"  {name} seed {row['seed']}: {row['status']} cost {row['expected_cost']:.6g}"
                  f" lower {row['lower']:.6g} gap {100 * row['gap']:.2f}% {row['time_s']:.3g} s"
                  f" (CPU {row['cpu_s']:.3g} s)"
                  f" k={row['table_k']}"
                  + (f" | baseline {b['status']} cost {b['expected_cost']:.6g} lower "
                     f"{b['lower']:.6g} gap {100 * b['gap']:.2f}% {b['time_s']:.3g} s"
                     if b else ""), flush=True)
            if (b and row["status"] == "optimal" and b["status"] == "optimal"
                    and abs(row["expected_cost"] - b["expected_cost"])
                    > 1e-7 * max(1.0, b["expected_cost"])):
                raise SystemExit(f"{name} seed {row['seed']}: the optima differ")
    print()
    print(table(results, limits))
    print(f"\nload after: {os.getloadavg()}; kernel load per process: "
          f"{results[0][1]['load_s']:.2f} s (excluded from every time)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
