"""Benchmark of the stand-alone lower bound ``sh_opt.bound``: how much of the gap it closes.

For each hunt: the perfect-information bound ``PI`` (exact where it fits, else sampled), the
bound ``B`` of :func:`sh_opt.bound` within the time limit, and a reference upper value ``U``:
the proved optimum where known, else the best of the paper's policies (``proximity``,
``probability``, ``prob-prox``, ``salesman``; exact evaluation where it fits, else the mean of
simulated hunts). The closed fraction is ``(B - PI) / (U - PI)``. The baseline, measured in
the same run (``--base PATH``, a checkout of the current main, in its own process), is what
main has as a lower bound: the certified lower bound of its ``sh_opt.solve`` with the same
time limit, where its solver fits, else nothing beyond ``PI``.

Sets:

``k8x3``
    8 objects x 3 distinct locations (24 support nodes), seeds 0-5: the reference is the
    optimum, proved by an untimed ``sh_opt.solve`` after the timed bound.
``k12x3``, ``k15x4``, ``k18x5``
    36, 60 and 90 support nodes (generated like ``k8x3``).
``tpplib``
    TPP-derived hunts of ``instances/tpplib`` (a sample; ``--tpp-files N``).

Usage::

    .venv/bin/python benchmarks/bench_bound.py --base /tmp/exact-base
    .venv/bin/python benchmarks/bench_bound.py --set k8x3 --seeds 3 --time-limit 60
"""

from __future__ import annotations

import argparse
import glob
import json
import math
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SETS = {
    "k8x3": (dict(n_nodes=25, n_objects=8, min_locations=3, max_locations=3), 6),
    "k12x3": (dict(n_nodes=37, n_objects=12, min_locations=3, max_locations=3), 2),
    "k15x4": (dict(n_nodes=61, n_objects=15, min_locations=4, max_locations=4), 1),
    "k18x5": (dict(n_nodes=91, n_objects=18, min_locations=5, max_locations=5), 1),
}
POLICIES = ("proximity", "probability", "prob-prox", "salesman")
#: Sets whose optimum is computed (by an untimed solve) as the reference.
KNOWN_OPTIMUM = ("k8x3",)


def _instances(name: str, seeds: list[int], tpp_files: int):
    import sh_opt

    if name == "tpplib":
        files = sorted(glob.glob(str(ROOT / "instances" / "tpplib" / "*.json")))[:tpp_files]
        return [sh_opt.read_instance(f) for f in files]
    kw = SETS[name][0]
    return [sh_opt.generate(seed=s, exclude_start=True, disjoint=True, name=f"{name}-s{s}",
                            **kw) for s in seeds]


def _best_policy(inst) -> tuple[float, str]:
    import sh_opt

    best, which = math.inf, ""
    for name in POLICIES:
        try:
            ev = sh_opt.evaluate(inst, name, method="auto", n_hunts=2000, seed=0)
        except Exception:  # a policy that cannot run on this hunt is left out
            continue
        if ev.expected_cost < best:
            best, which = float(ev.expected_cost), name
    return best, which


def run_new(name: str, seeds: list[int], time_limit: float, tpp_files: int) -> dict:
    """This checkout: PI, the bound, and the reference value per hunt."""
    import sh_opt

    sh_opt.bound(sh_opt.generate(6, n_objects=3, seed=0), time_limit=10)  # load kernels
    rows = []
    for inst in _instances(name, seeds, tpp_files):
        t = time.perf_counter()
        res = sh_opt.bound(inst, time_limit=time_limit, seed=0)
        wall = time.perf_counter() - t
        pi = res.bounds.get("perfect-information",
                            res.bounds.get("perfect-information-sampled", math.nan))
        pi_kind = "exact" if "perfect-information" in res.bounds else "sampled"
        if math.isnan(pi):  # sample it for the reference
            from sh_opt.exact.bound import _sampled_offline

            s = _sampled_offline(inst, time.perf_counter() + time_limit, 0, 2000)
            pi = s[0] if s else math.nan
        if res.status.value == "optimal":
            upper, ref = res.lower_bound, "optimum"
        elif name in KNOWN_OPTIMUM:  # solved to the proved optimum (untimed)
            upper, ref = sh_opt.solve(inst).expected_cost, "optimum"
        else:
            upper, ref = _best_policy(inst)
        rows.append(dict(instance=inst.name, support=len(inst.support),
                         objects=inst.n_objects, pi=pi, pi_kind=pi_kind,
                         bound=res.lower_bound, method=res.method, status=res.status.value,
                         sampled=res.sampled, time_s=wall, upper=upper, ref=ref))
    return dict(rows=rows, module=sh_opt.__file__,
                maxrss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def run_base(name: str, seeds: list[int], time_limit: float, tpp_files: int) -> dict:
    """The baseline checkout: its solver's certified lower bound where it fits."""
    import sh_opt

    sh_opt.solve(sh_opt.generate(6, n_objects=3, seed=0))
    rows = []
    for inst in _instances(name, seeds, tpp_files):
        t = time.perf_counter()
        try:
            res = sh_opt.solve(inst, time_limit=time_limit)
            lb, status = float(res.lower_bound), str(res.status.value)
        except Exception as exc:  # too large for its solver
            lb, status = math.nan, f"n/a ({type(exc).__name__})"
        rows.append(dict(instance=inst.name, bound=lb, status=status,
                         time_s=time.perf_counter() - t))
    return dict(rows=rows, module=sh_opt.__file__,
                maxrss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)


def _closed(b: float, pi: float, u: float) -> float:
    if any(math.isnan(x) for x in (b, pi, u)) or u <= pi:
        return math.nan
    return (max(b, pi) - pi) / (u - pi)


def table(results) -> str:
    head = ("| set | hunt | support | PI | bound | method (status) | time (s) | reference |"
            " closed | baseline bound (status) | baseline closed |")
    lines = [head, "|" + "---|" * 11]
    for name, new, base in results:
        for i, r in enumerate(new["rows"]):
            b = base["rows"][i] if base else None
            pi = f"{r['pi']:.6g}" + ("" if r["pi_kind"] == "exact" else " (s)")
            cl = _closed(r["bound"], r["pi"], r["upper"])
            bcl = _closed(b["bound"], r["pi"], r["upper"]) if b else math.nan
            bb = (f"{b['bound']:.6g} ({b['status']})" if b and not math.isnan(b["bound"])
                  else (f"- ({b['status']})" if b else "-"))
            lines.append(
                f"| {name} | {r['instance']} | {r['support']} | {pi} | {r['bound']:.6g}"
                f"{' (s)' if r['sampled'] else ''} | {r['method']} ({r['status']}) | "
                f"{r['time_s']:.3g} | {r['upper']:.6g} ({r['ref']}) | "
                f"{100 * cl:.0f}% | {bb} | "
                + ("-" if math.isnan(bcl) else f"{100 * bcl:.0f}%") + " |"
            )
    return "\n".join(lines)


def _child(kind: str, name: str, seeds, limit, tpp_files, base: str | None) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", kind, "--set", name,
           "--seed-list", ",".join(map(str, seeds)), "--time-limit", str(limit),
           "--tpp-files", str(tpp_files)]
    env = dict(os.environ)
    if base:
        env["PYTHONPATH"] = os.path.abspath(base)
    out = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env,
                         cwd="/tmp" if base else None).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--set", choices=[*SETS, "tpplib"], action="append")
    ap.add_argument("--seeds", type=int)
    ap.add_argument("--time-limit", type=float, default=60.0)
    ap.add_argument("--tpp-files", type=int, default=4)
    ap.add_argument("--base", metavar="PATH", help="checkout of the baseline sh_opt")
    ap.add_argument("--child", choices=("new", "base"), help=argparse.SUPPRESS)
    ap.add_argument("--seed-list", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    names = args.set or [*SETS, "tpplib"]
    if args.child:
        (name,) = names
        seeds = [int(s) for s in args.seed_list.split(",") if s]
        fn = run_new if args.child == "new" else run_base
        print(json.dumps(fn(name, seeds, args.time_limit, args.tpp_files)))
        return 0
    print(f"load: {os.getloadavg()}", flush=True)
    results = []
    for name in names:
        n = args.seeds or (SETS[name][1] if name in SETS else 0)
        seeds = list(range(n))
        new = _child("new", name, seeds, args.time_limit, args.tpp_files, None)
        base = (_child("base", name, seeds, args.time_limit, args.tpp_files, args.base)
                if args.base else None)
        results.append((name, new, base))
        print(table([(name, new, base)]).splitlines()[-len(new["rows"]):] and "\n".join(
            table([(name, new, base)]).splitlines()[2:]), flush=True)
    print()
    print(table(results))
    closed = [_closed(r["bound"], r["pi"], r["upper"]) for name, new, _ in results
              for r in new["rows"] if name == "k8x3"]
    if closed:
        print(f"\nk8x3: median closed {100 * statistics.median(closed):.0f}%, "
              f"min {100 * min(closed):.0f}% (target: at least 50% within the time limit)")
    rss = max(new["maxrss_bytes"] for _, new, _ in results) / 2**20
    print(f"peak RSS (this checkout): {rss:.0f} MB; load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
