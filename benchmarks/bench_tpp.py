"""Benchmark: the TPP branch-and-cut on every TPPLIB file against the published optima.

    .venv/bin/python benchmarks/bench_tpp.py [--dir /work/shared/tpplib] [--only REGEX]
        [--time-limit S] [--time-limit-100 S] [--baseline REGEX] [--no-baseline]
        [--baseline-ref REV]
        [--connectivity auto] [--tree auto|ours|highs] [--jsonl FILE] [--no-bench]

Runs every ``*.tpp`` of ``--dir`` and of ``--dir/bench`` (119 files) whose name matches
``--only``, with the time limit of its size (``--time-limit`` for 50 nodes, default 30 s;
``--time-limit-100`` for 100 nodes, default 240 s: above the targets of 10 s and 120 s, so
that a miss is measured rather than cut off), and compares with OPT of the Baseline tables.

* One Markdown row per file: published OPT, our cost, lower bound, status, seconds; then the
  README table: per class (EEuclideo 50, EEuclideo 100, CapEuclideo 50x50, 50x100, 100x50)
  solved / count, within the target (10 s / 120 s), median and worst time.
* **MISMATCH**: a proven optimum that differs from the published one, or a lower bound above
  it, is printed loudly (stdout and stderr) and the exit code is 1. (The tables' rows with
  ``Sec >= 18000`` are best known values, not proven; a cost below one is reported as
  ``BETTER`` and is not a mismatch.)
* **Baseline in the same run**: the solver of ``--baseline-ref`` (default ``27b34f0``, the
  previous release; ``git show REF:...`` of
  ``sh_opt/tpp/{_milp,_formulation,_tour}.py`` into a temporary package, nothing committed)
  on the files matching ``--baseline`` (default: the 15 files of ``--dir`` itself), same
  limits, same process, interleaved with ours file by file.
* The machine's load (``os.getloadavg``) is printed at the start and the end, and every time
  comes with the process CPU time of the call (HiGHS runs on one thread in this process):
  on a shared, overloaded machine the wall time mostly measures the others' load, the CPU
  time what the solver needed.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from sh_opt.tpp import read_tpp, solve

CLASSES = [
    ("EEuclideo 50", r"^EEuclideo\.50\."),
    ("EEuclideo 100", r"^EEuclideo\.100\."),
    ("CapEuclideo 50×50", r"^CapEuclideo\.50\.50\."),
    ("CapEuclideo 50×100", r"^CapEuclideo\.50\.100\."),
    ("CapEuclideo 100×50", r"^CapEuclideo\.100\.50\."),
]
TARGET = {50: 10.0, 100: 120.0}


def published(folder: Path) -> dict[str, tuple[int, float]]:
    """Instance name -> (OPT, Sec) from the two baseline tables."""
    out: dict[str, tuple[int, float]] = {}
    for name in ("Baseline_EEuclideo.csv", "Baseline_CapEuclideo.csv"):
        path = folder / name
        if path.exists():
            with path.open() as fh:
                for row in csv.DictReader(fh):
                    out[row["Instance"]] = (int(row["OPT"]), float(row["Sec"]))
    return out


def class_of(name: str) -> str:
    for label, pattern in CLASSES:
        if re.search(pattern, name):
            return label
    return "other"


def load_baseline(ref: str = "27b34f0"):
    """``solve_arrays`` of ``ref``'s solver, from ``git show`` into a temporary package."""
    root = Path(__file__).resolve().parents[1]
    tmp = Path(tempfile.mkdtemp(prefix="tpp-base-"))
    pkg = tmp / "tpp_base"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    # every private module of the package at ``ref`` (_milp, _formulation, _tour, and _bnb,
    # _flow where they exist); the public ones (model) from the installed package
    listing = subprocess.run(["git", "ls-tree", "--name-only", ref, "sh_opt/tpp/"], cwd=root,
                             check=True, capture_output=True, text=True).stdout.split()
    for path in listing:
        mod = Path(path).stem
        if not (mod.startswith("_") and not mod.startswith("__") and path.endswith(".py")):
            continue
        src = subprocess.run(["git", "show", f"{ref}:{path}"], cwd=root,
                             check=True, capture_output=True, text=True).stdout
        src = src.replace("from .model import", "from sh_opt.tpp.model import")
        (pkg / f"{mod}.py").write_text(src)
    sys.path.insert(0, str(tmp))
    return importlib.import_module("tpp_base._milp").solve_arrays


def _cpu() -> float:
    """CPU seconds of this process and of its ended children (the hard-gap tree's worker
    processes, ``sh_opt.tpp._parallel``, are joined before the solve returns)."""
    t = os.times()
    return time.process_time() + t.children_user + t.children_system


def run_baseline(solve_arrays, tpp, limit: float) -> tuple[float, float, str, float, float]:
    t0, c0 = time.perf_counter(), _cpu()
    raw = solve_arrays(tpp.dist, tpp.depot, tpp.price, tpp.quantity, tpp.demand,
                       open_path=False, time_limit=limit, integral=True, connectivity="auto")
    wall, cpu = time.perf_counter() - t0, _cpu() - c0
    status = "optimal" if raw.status == "OPTIMAL" else "time-limit"
    return raw.routing_cost + raw.purchase_cost, raw.lower_bound, status, wall, cpu


def summary(rows: list[dict], key_time: str, key_status: str,
            key_cpu: str = "cpu_s") -> list[str]:
    lines = ["| class | solved / count | within target | median time (s) | worst time (s) "
             "| median CPU (s) | worst CPU (s) |",
             "|---|---|---|---|---|---|---|"]
    for label, _ in CLASSES:
        sel = [r for r in rows if r["class"] == label and r.get(key_status)]
        if not sel:
            continue
        times = [r[key_time] for r in sel]
        solved = sum(r[key_status] == "optimal" for r in sel)
        within = sum(r[key_status] == "optimal" and r[key_time] <= TARGET[r["nodes"]]
                     for r in sel)
        target = TARGET[sel[0]["nodes"]]
        cpus = [r[key_cpu] for r in sel]
        lines.append(f"| {label} | {solved} / {len(sel)} | {within} (≤ {target:g} s) | "
                     f"{statistics.median(times):.1f} | {max(times):.1f} | "
                     f"{statistics.median(cpus):.1f} | {max(cpus):.1f} |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dir", default="/work/shared/tpplib")
    ap.add_argument("--only", default="", help="regular expression on file names")
    ap.add_argument("--time-limit", type=float, default=30.0, help="seconds, 50-node files")
    ap.add_argument("--time-limit-100", type=float, default=240.0,
                    help="seconds, 100-node files")
    ap.add_argument("--baseline", default=None, metavar="REGEX",
                    help="files on which the baseline solver runs too (default: those of --dir)")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--baseline-ref", default="27b34f0",
                    help="git revision whose solver is the baseline (default: the release)")
    ap.add_argument("--connectivity", default="auto", choices=["auto", "flow", "cuts"])
    ap.add_argument("--tree", default="auto", choices=["auto", "ours", "highs"],
                    help="our branch-and-cut tree, HiGHS's MILP, or auto (the default: "
                         "ours up to 60 nodes and on a root gap below 1.5%% or above 9%%)")
    ap.add_argument("--jsonl", default=None, help="also append one JSON object per file here")
    ap.add_argument("--no-bench", action="store_true",
                    help="only the files of --dir itself, not those of --dir/bench")
    args = ap.parse_args(argv)
    folder = Path(args.dir)
    opt = published(folder)
    extra = [] if args.no_bench else list((folder / "bench").glob("*.tpp"))
    files = sorted(list(folder.glob("*.tpp")) + extra,
                   key=lambda p: (class_of(p.stem), p.name))
    files = [p for p in files if re.search(args.only, p.name)]
    base = None if args.no_baseline else load_baseline(args.baseline_ref)
    top = {p.name for p in folder.glob("*.tpp")}
    print(f"load average at start: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} cores); {len(files)} files; tree={args.tree}", flush=True)
    print("| instance | nodes | K | published OPT | ours | lower bound | status | time (s) "
          "| CPU (s) | base: status (cost / bound) | base: time (s) | base: CPU (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    rows: list[dict] = []
    mismatches: list[str] = []
    for path in files:
        tpp = read_tpp(path)
        limit = args.time_limit if tpp.n_nodes <= 50 else args.time_limit_100
        pub, sec = opt.get(tpp.name, (None, None))
        c0 = _cpu()
        res = solve(tpp, time_limit=limit, connectivity=args.connectivity, tree=args.tree)
        cpu = _cpu() - c0
        row = {"instance": tpp.name, "class": class_of(tpp.name), "nodes": tpp.n_nodes,
               "products": tpp.n_products, "published": pub, "cost": res.cost,
               "lower_bound": res.lower_bound, "status": res.status.value,
               "runtime_s": res.runtime_s, "cpu_s": cpu, "cuts": res.cuts,
               "tree": args.tree, "nodes_or_runs": res.iterations}
        flag = ""
        if pub is not None:
            if res.status.value == "optimal" and res.cost != pub:
                flag = "MISMATCH"
            elif res.lower_bound > pub + 1e-6:
                flag = "MISMATCH (bound above the published optimum)"
            elif res.cost < pub - 1e-6:
                flag = "BETTER than published" + (" (best known)" if sec >= 18000 else "")
        if flag.startswith("MISMATCH"):
            msg = f"MISMATCH: {tpp.name}: ours {res.cost:g} ({res.status.value}, bound " \
                  f"{res.lower_bound:g}), published {pub}"
            mismatches.append(msg)
            print(f"!!!!!! {msg}", file=sys.stderr, flush=True)
        b_cell = " |  | "
        with_base = base is not None and (
            bool(re.search(args.baseline, path.name)) if args.baseline else path.name in top)
        if with_base:
            bc, blb, bstatus, btime, bcpu = run_baseline(base, tpp, limit)
            row.update(base_status=bstatus, base_time=btime, base_cpu=bcpu, base_cost=bc,
                       base_lb=blb)
            b_cell = f"{bstatus} ({bc:g} / {blb:g}) | {btime:.1f} | {bcpu:.1f}"
        rows.append(row)
        print(f"| {tpp.name} | {tpp.n_nodes} | {tpp.n_products} | {pub} | {res.cost:g} | "
              f"{res.lower_bound:g} | {res.status.value} | {res.runtime_s:.1f} | {cpu:.1f} | "
              f"{b_cell} |"
              f"{' **' + flag + '**' if flag else ''}", flush=True)
        if args.jsonl:
            with open(args.jsonl, "a") as fh:
                fh.write(json.dumps(row) + "\n")
    print()
    print("Ours (every file):")
    print("\n".join(summary(rows, "runtime_s", "status")))
    based = [r for r in rows if "base_status" in r]
    if based:
        print()
        print(f"Same run, the {len(based)} files on which the baseline ({args.baseline_ref}) "
              "also ran:")
        print("| solver | solved / count | median time (s) | worst time (s) | total CPU (s) |")
        print("|---|---|---|---|---|")
        for label, kt, ks, kc in (("this branch", "runtime_s", "status", "cpu_s"),
                                  (args.baseline_ref, "base_time", "base_status", "base_cpu")):
            times = [r[kt] for r in based]
            print(f"| {label} | {sum(r[ks] == 'optimal' for r in based)} / {len(based)} | "
                  f"{statistics.median(times):.1f} | {max(times):.1f} | "
                  f"{sum(r[kc] for r in based):.1f} |")
    print(f"\nload average at end: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if mismatches:
        print("\n" + "\n".join(f"!!!!!! {m}" for m in mismatches))
        print(f"{len(mismatches)} MISMATCH(ES) against the published optima", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
