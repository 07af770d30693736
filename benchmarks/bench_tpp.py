"""Benchmark: the TPP branch-and-cut on the shared TPPLIB files against the published optima.

    .venv/bin/python benchmarks/bench_tpp.py [--dir /work/shared/tpplib] [--time-limit 60]
        [--time-limit-100 600] [--connectivity auto flow cuts] [--repeat 1] [--only REGEX]

Prints one Markdown row per (file, connectivity): instance, published OPT (Baseline_*.csv),
our objective, lower bound, status, median wall time over ``--repeat`` runs. ``flow`` and
``cuts``, ``auto`` are the connectivity modes of :func:`sh_opt.tpp.solve` (the baseline of the
choice is measured in the same run); ``--cpsat`` adds OR-Tools CP-SAT on the same file.
"""

from __future__ import annotations

import argparse
import csv
import re
import statistics
import sys
from pathlib import Path

from sh_opt.tpp import read_tpp, solve


def published(folder: Path) -> dict[str, int]:
    """Instance name -> OPT from the two baseline tables."""
    out: dict[str, int] = {}
    for name in ("Baseline_EEuclideo.csv", "Baseline_CapEuclideo.csv"):
        path = folder / name
        if path.exists():
            with path.open() as fh:
                for row in csv.DictReader(fh):
                    out[row["Instance"]] = int(row["OPT"])
    return out


def cpsat_baseline(tpp, time_limit: float) -> tuple[float, float, str, float]:
    """The alternative we measured against: OR-Tools CP-SAT, ``AddCircuit`` with optional
    markets (self-loop literals), integer purchases; one worker like HiGHS. Returns
    (objective, bound, status, seconds)."""
    from ortools.sat.python import cp_model

    n, k = tpp.n_nodes, tpp.n_products
    d = tpp.dist.astype(int)
    m = cp_model.CpModel()
    arcs, visit, obj = [], {}, []
    for i in range(n):
        if i != tpp.depot:
            visit[i] = m.NewBoolVar(f"y{i}")
            arcs.append((i, i, visit[i].Not()))
        for j in range(n):
            if i != j:
                lit = m.NewBoolVar(f"x{i}_{j}")
                arcs.append((i, j, lit))
                obj.append(int(d[i, j]) * lit)
    m.AddCircuit(arcs)
    for p in range(k):
        need = int(tpp.demand[p])
        if need == 0:
            continue
        buys = []
        for i in tpp.markets_of(p):
            i = int(i)
            z = m.NewIntVar(0, int(min(tpp.quantity[i, p], need)), f"z{i}_{p}")
            m.Add(z <= int(min(tpp.quantity[i, p], need)) * visit[i])
            buys.append(z)
            obj.append(int(tpp.price[i, p]) * z)
        m.Add(sum(buys) == need)
    m.Minimize(sum(obj))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = time_limit
    solver.parameters.num_workers = 1
    status = solver.Solve(m)
    name = {cp_model.OPTIMAL: "optimal", cp_model.FEASIBLE: "time-limit"}.get(status, "none")
    value = solver.ObjectiveValue() if name != "none" else float("nan")
    return value, solver.BestObjectiveBound(), name, solver.WallTime()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", default="/work/shared/tpplib")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds, 50-node files")
    ap.add_argument("--time-limit-100", type=float, default=600.0, help="seconds, larger files")
    ap.add_argument("--connectivity", nargs="+", default=["auto"], choices=["auto", "flow", "cuts"])
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--cpsat", action="store_true",
                    help="also run the CP-SAT baseline (same time limit, one worker)")
    ap.add_argument("--only", default="", help="regular expression on file names")
    args = ap.parse_args(argv)
    folder = Path(args.dir)
    opt = published(folder)
    files = sorted(folder.glob("*.tpp"), key=lambda p: (read_tpp(p).n_nodes, p.name))
    print("| instance | nodes | products | published OPT | ours | lower bound | status | "
          "connectivity | time (s) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for path in files:
        if not re.search(args.only, path.name):
            continue
        tpp = read_tpp(path)
        limit = args.time_limit if tpp.n_nodes <= 50 else args.time_limit_100
        for mode in args.connectivity:
            times, res = [], None
            for _ in range(args.repeat):
                res = solve(tpp, time_limit=limit, connectivity=mode)
                times.append(res.solve_time_s)
            assert res is not None
            print(f"| {tpp.name} | {tpp.n_nodes} | {tpp.n_products} | {opt.get(tpp.name, '?')} "
                  f"| {res.objective:g} | {res.lower_bound:g} | {res.status.value} | {mode} "
                  f"| {statistics.median(times):.1f} |", flush=True)
        if args.cpsat:
            value, bound, status, secs = cpsat_baseline(tpp, limit)
            print(f"| {tpp.name} | {tpp.n_nodes} | {tpp.n_products} | {opt.get(tpp.name, '?')} "
                  f"| {value:g} | {bound:g} | {status} | CP-SAT baseline | {secs:.1f} |",
                  flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
