"""Does ``sh_opt.solve`` hold its time limit when the CPU is starved?

A 10 x 3 hunt (30 support nodes, the ``k10x3`` family of ``bench_optimal.py``, seed 0) is
solved with ``time_limit`` while ``--burners`` busy-loop processes compete for the cores. The
solver runs in its own process (so a baseline checkout can be imported instead, ``--base
PATH``, through ``PYTHONPATH``), after an untimed small solve that loads the numba kernels.
The table gives the wall and CPU time of the solve, how far the wall time went over the limit,
and what the solve returned; with ``--base`` the two solvers run one after the other in the
same run, each with the same number of burners, ``--runs`` times each (the median row).

Usage::

    .venv/bin/python benchmarks/bench_time_limit.py --limit 60 --burners 3
    .venv/bin/python benchmarks/bench_time_limit.py --limit 60 --burners 3 --base /tmp/exact-base
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

_CHILD = r"""
import json, sys, time
import sh_opt
lim = float(sys.argv[1])
sh_opt.solve(sh_opt.generate(6, n_objects=3, seed=0))  # loads the kernels, untimed
inst = sh_opt.generate(31, n_objects=10, min_locations=3, max_locations=3, seed=0,
                       exclude_start=True, disjoint=True)
print("ready", flush=True)
sys.stdin.readline()  # the burners are running
t, c = time.perf_counter(), time.process_time()
res = sh_opt.solve(inst, time_limit=lim, max_memory_bytes=8 << 30)
wall, cpu = time.perf_counter() - t, time.process_time() - c
cost = getattr(res, "expected_cost", None)
if cost is None:
    cost = res.value
print(json.dumps({"module": sh_opt.__file__, "wall": wall, "cpu": cpu,
                  "status": str(getattr(res.status, "value", res.status)), "cost": cost,
                  "lower_bound": res.lower_bound, "gap": res.gap}), flush=True)
"""


def _load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def _run(limit: float, burners: int, base: str | None) -> dict:
    env = dict(os.environ)
    if base:
        env["PYTHONPATH"] = os.path.abspath(base)
    child = subprocess.Popen([sys.executable, "-c", _CHILD, str(limit)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=env,
                             cwd="/tmp" if base else None)
    assert child.stdout is not None and child.stdin is not None
    if child.stdout.readline().strip() != "ready":
        raise SystemExit("the solver process did not start")
    burn = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(burners)]
    try:
        time.sleep(1.0)
        load0 = _load()
        child.stdin.write("go\n")
        child.stdin.flush()
        row = json.loads(child.stdout.readline())
        row["load"] = f"{load0} -> {_load()}"
    finally:
        for b in burn:
            b.kill()
        child.wait()
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--limit", type=float, default=60.0, help="time_limit in seconds")
    ap.add_argument("--burners", type=int, default=3, help="busy-loop processes beside it")
    ap.add_argument("--runs", type=int, default=1, help="runs per solver (median reported)")
    ap.add_argument("--base", metavar="PATH", help="a baseline checkout of sh_opt")
    args = ap.parse_args()
    solvers = [("this checkout", None)] + ([("baseline", args.base)] if args.base else [])
    print(f"time_limit {args.limit:g} s, {args.burners} busy loops, {args.runs} run(s) each\n")
    print("| solver | wall (s) | over the limit | CPU (s) | status | cost | lower bound | gap |"
          " load |")
    print("|---|---:|---:|---:|---|---:|---:|---:|---|")
    modules = []
    for label, base in solvers:
        rows = sorted((_run(args.limit, args.burners, base) for _ in range(args.runs)),
                      key=lambda r: r["wall"])
        r = rows[len(rows) // 2]
        modules.append(f"{label}: {r['module']}")
        if base and modules[0].split(": ")[1] == r["module"]:
            raise SystemExit("the baseline imported this checkout's sh_opt; check --base")
        walls = ", ".join(f"{x['wall']:.1f}" for x in rows)
        print(f"| {label} | {statistics.median(x['wall'] for x in rows):.1f} ({walls}) | "
              f"{r['wall'] - args.limit:+.1f} s | {r['cpu']:.1f} | {r['status']} | "
              f"{r['cost']:,.1f} | {r['lower_bound']:,.1f} | {100 * r['gap']:.2f}% | "
              f"{r['load']} |")
    print()
    print("modules:", "; ".join(modules))


if __name__ == "__main__":
    main()
