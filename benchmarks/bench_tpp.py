"""Benchmark: the TPP branch-and-cut on the shared TPPLIB files against the published optima.

    .venv/bin/python benchmarks/bench_tpp.py [--dir /work/shared/tpplib] [--time-limit 60]
        [--time-limit-100 600] [--connectivity auto flow cuts] [--repeat 1] [--only REGEX]

Prints one Markdown row per (file, connectivity): instance, published OPT (Baseline_*.csv),
our objective, lower bound, status, median wall time over ``--repeat`` runs. ``flow`` and
``cuts``, ``auto`` are the connectivity modes of :func:`sh_opt.tpp.solve` (the baseline of the
choice is measured in the same run).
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", default="/work/shared/tpplib")
    ap.add_argument("--time-limit", type=float, default=60.0, help="seconds, 50-node files")
    ap.add_argument("--time-limit-100", type=float, default=600.0, help="seconds, larger files")
    ap.add_argument("--connectivity", nargs="+", default=["auto"], choices=["auto", "flow", "cuts"])
    ap.add_argument("--repeat", type=int, default=1)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
