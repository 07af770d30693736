"""Benchmark: ``table-rollout`` against the Bayes optimum, the old ``rollout`` and the paper's
best policy, exact expected costs, and milliseconds per decision (issue 10's first target).

    .venv/bin/python benchmarks/bench_rollout.py --part cost            # exact costs table
    .venv/bin/python benchmarks/bench_rollout.py --part time
    .venv/bin/python benchmarks/bench_rollout.py --part profile --families kx3 --ks 7 8

``--part profile``: the first decision of each instance on a cold memo, CPU time and the
states each part evaluated (memo entries per base rule, ``V1``, ``V2``).

Instances: ``paper10`` (``instances/generated/paper-n10-s*``, paper rule, 10 nodes), ``kx3``
(K objects x 3 disjoint places, K = 4..8, 12-24 support, ``--seeds`` seeds per K, generated
as in ``bench_anytime.py``; seeds 0-2 of 6 x 3 and 8 x 3 are the shipped
``instances/generated/hard-{6,8}x3-s{0,1,2}``, same content hash; ``--families hard`` reads
those files).

``--part cost``: the optimum (``sh_opt.solve``, cached in ``--optima``, keyed by the
instance's content hash, recomputed when missing), and ``sh_opt.evaluate`` (exact) of
``table-rollout`` (default settings, and ``fast``: one step over the two cheap rules), of the
old ``rollout`` with the settings
``bench_anytime.py`` uses (``estimator="open-loop", prune=6``) and of the paper's policies
(the best one is shown). Prints one row per instance and the worst gap per family.

``--part time``: time per decision of the same policies in ``--hunts`` hunts per instance
(arrangements sampled from the prior, seed 0), each hunt a fresh session: the policy is
prepared again (the sub-hunt tables are reused, they are a function of the instance; the memo
of base values starts empty), and every decision of the hunt is timed, wall
(``perf_counter``) and CPU (``process_time``); numba compilation is kept out by one untimed
hunt first. Prints the median and p95 per decision and the slowest first decision per family,
with ``uptime`` before and after. The same run times ``bayes-open-loop`` (where it runs) and
``prob-prox`` as baselines.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import sh_opt
from sh_opt.batch.task import instance_hash
from sh_opt.belief import Belief
from sh_opt.errors import PolicyError
from sh_opt.hunt import found_masks, sample_arrangements
from sh_opt.policies import get

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER = ["proximity", "probability", "prob-prox", "salesman", "bayes-open-loop"]
OLD_ROLLOUT = {"estimator": "open-loop", "prune": 6}
#: The compared settings of table-rollout: the defaults, and the one-step "fast" variant.
NEW = {"table-rollout": {}, "fast": {"bases": ["prob-prox", "proximity"], "top": 0, "top3": 0}}


def kx3(k: int, seed: int) -> sh_opt.Instance:
    """K objects x 3 places on 3K + 1 nodes, disjoint, never at the start (as hard-KxS)."""
    return sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                           seed=seed, name=f"kx3-{k}x3-s{seed}", exclude_start=True,
                           disjoint=True)


def instances(families: list[str], seeds: int,
              ks: tuple[int, ...] = (4, 5, 6, 7, 8)) -> list[tuple[str, sh_opt.Instance]]:
    out = []
    if "paper10" in families:
        out += [("paper10", sh_opt.read(ROOT / f"instances/generated/paper-n10-s{s}.json"))
                for s in range(5)]
    if "kx3" in families:
        out += [(f"{k}x3", kx3(k, s)) for k in ks for s in range(seeds)]
    if "hard" in families:
        out += [(f"{k}x3", sh_opt.read(ROOT / f"instances/generated/hard-{k}x3-s{s}.json"))
                for k in (6, 8) for s in range(3)]
    return out


def uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


# ---------------------------------------------------------------------- cost
def optimum(inst: sh_opt.Instance, cache: Path, limit: float) -> tuple[float, str]:
    """The Bayes optimum (``sh_opt.solve``) and its status, cached by content hash."""
    store = json.loads(cache.read_text()) if cache.exists() else {}
    key = instance_hash(inst)
    if key not in store:
        res = sh_opt.solve(inst, time_limit=limit)
        store[key] = {"name": inst.name, "expected_cost": res.expected_cost,
                      "lower_bound": res.lower_bound, "status": str(res.status.value),
                      "runtime_s": res.runtime_s}
        cache.write_text(json.dumps(store, indent=1, sort_keys=True))
    row = store[key]
    return row["expected_cost"], row["status"]


def exact_cost(inst: sh_opt.Instance, name: str, **settings) -> float:
    try:
        return sh_opt.evaluate(inst, get(name, **settings)).expected_cost
    except PolicyError:
        return float("nan")


def _gap(v: float, opt: float) -> str:
    return f"{v:.1f} ({100 * (v / opt - 1):+.2f}%)" if np.isfinite(v) else "–"


def run_cost(args) -> None:
    NEW["table-rollout"] = args.settings
    print(f"# load: {uptime()}")
    print("| family | instance | support | optimum | table-rollout | fast | old rollout | best "
          "paper policy | prepare (s) | table k (MiB) |")
    print("|---|---|---:|---:|---:|---:|---:|---|---:|---:|")
    worst: dict[str, dict[str, list[float]]] = {}
    for fam, inst in instances(args.families, args.seeds, args.ks):
        opt, status = optimum(inst, args.optima, args.solve_limit)
        vals = {}
        info = {}
        for label, settings in NEW.items():
            pol = get("table-rollout", **settings)
            vals[label] = sh_opt.evaluate(inst, pol).expected_cost
            info = pol.info()
        vals["old"] = exact_cost(inst, "rollout", **OLD_ROLLOUT) if args.old else float("nan")
        paper = {p: exact_cost(inst, p) for p in PAPER}
        best = min(paper, key=lambda p: paper[p] if np.isfinite(paper[p]) else np.inf)
        vals["paper"] = paper[best]
        star = "" if status == "optimal" else f" ({status})"
        support = len(inst.support - {inst.start})
        print(f"| {fam} | {inst.name} | {support} | {opt:.1f}{star} "
              f"| {_gap(vals['table-rollout'], opt)} | {_gap(vals['fast'], opt)} "
              f"| {_gap(vals['old'], opt)} | {best} {_gap(vals['paper'], opt)} "
              f"| {info['prepare_s']:.2f} | {info['table_k']} "
              f"({info['table_bytes'] / 2**20:.0f}) |", flush=True)
        for label, v in vals.items():
            worst.setdefault(label, {}).setdefault(fam, []).append(100 * (v / opt - 1))
    for label, fams in worst.items():
        print(f"\nworst gap of {label} per family: " + ", ".join(
            f"{f} {np.nanmax(v):+.2f}% (n={len(v)})" for f, v in fams.items()))
    print(f"# load: {uptime()}")


# ---------------------------------------------------------------------- time
def time_hunts(inst: sh_opt.Instance, pol, arrangements: np.ndarray) -> dict[str, list]:
    """Wall and CPU seconds of every decision, a fresh ``prepare`` per hunt."""
    wall, cpu, first = [], [], []
    for arr in arrangements:
        pol.prepare(inst)
        fm = found_masks(inst, [int(x) for x in arr])
        b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
        i = 0
        while not b.done:
            t0, c0 = time.perf_counter(), time.process_time()
            a = pol.choose(b)
            c1, t1 = time.process_time(), time.perf_counter()
            wall.append(t1 - t0)
            cpu.append(c1 - c0)
            if i == 0:
                first.append(t1 - t0)
            i += 1
            b = b.observe_mask(a, fm.get(a, 0))
    return {"wall": wall, "cpu": cpu, "first": first}


def run_time(args) -> None:
    print(f"# load before: {uptime()}")
    rows: dict[tuple[str, str], dict[str, list]] = {}
    specs = [("table-rollout", args.settings), ("table-rollout", NEW["fast"]),
             ("prob-prox", {})]
    if args.old:
        specs.append(("rollout", OLD_ROLLOUT))
    specs.append(("bayes-open-loop", {}))
    if args.only:
        specs = specs[:1]
    for fam, inst in instances(args.families, args.seeds, args.ks):
        arrs = sample_arrangements(inst, args.hunts, 0)
        for name, settings in specs:
            if name == "bayes-open-loop" and len(inst.support) > 16:
                continue  # 0.5 s per decision at 18 support: left out of the timing
            pol = get(name, **settings)
            try:
                time_hunts(inst, pol, arrs[:1])  # compile and warm, untimed
            except PolicyError:
                continue
            got = time_hunts(inst, pol, arrs)
            label = "fast" if settings is NEW["fast"] else name
            acc = rows.setdefault((fam, label), {"wall": [], "cpu": [], "first": []})
            for k in acc:
                acc[k] += got[k]
    print(f"\n{args.hunts} hunts per instance, a fresh session each; ms per decision")
    print("| family | policy | decisions | median wall | p95 wall | max wall | median CPU "
          "| p95 CPU | slowest first decision |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for (fam, name), acc in rows.items():
        w, c = 1e3 * np.array(acc["wall"]), 1e3 * np.array(acc["cpu"])
        print(f"| {fam} | {name} | {len(w)} | {np.median(w):.3f} | {np.percentile(w, 95):.3f} "
              f"| {w.max():.2f} | {np.median(c):.3f} | {np.percentile(c, 95):.3f} "
              f"| {1e3 * max(acc['first']):.2f} |")
    print(f"# load after: {uptime()}")


def run_profile(args) -> None:
    """The first decision of every instance on a cold memo: CPU ms (best of 3 fresh
    sessions, compile excluded), the decision, and the memo entries it made per tag (one per
    base rule, then V1, V2), i.e. how many states each part evaluated."""
    from sh_opt.policies import _rollout_kernels as kern
    from sh_opt.policies._rollout_core import BASE_NAMES

    print(f"# load before: {uptime()}")
    tags = [*BASE_NAMES, "V1", "V2"]
    print("| instance | support | CPU ms | decision | memo entries | "
          + " | ".join(tags) + " |")
    print("|---|---:|---:|---:|---:|" + "---:|" * len(tags))
    for _fam, inst in instances(args.families, args.seeds, args.ks):
        pol = get("table-rollout", **args.settings)
        b = Belief.prior(inst).observe_mask(inst.start, 0)
        pol.prepare(inst)
        pol.choose(b)  # compile, untimed
        best = np.inf
        for _ in range(3):
            pol.prepare(inst)
            c0 = time.process_time()
            a = pol.choose(b)
            best = min(best, time.process_time() - c0)
        keys = np.fromiter(pol.memo_.keys(), dtype=np.int64)
        per = np.bincount(keys % kern.N_TAGS, minlength=kern.N_TAGS)
        support = len(inst.support - {inst.start})
        print(f"| {inst.name} | {support} | {1e3 * best:.2f} | {a} | {len(keys)} | "
              + " | ".join(str(int(x)) for x in per) + " |", flush=True)
    print(f"# load after: {uptime()}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("cost", "time", "profile"), default="cost")
    ap.add_argument("--families", nargs="+", default=["paper10", "kx3"],
                    choices=("paper10", "kx3", "hard"))
    ap.add_argument("--seeds", type=int, default=6, help="seeds per K of the kx3 family")
    ap.add_argument("--ks", type=int, nargs="+", default=[4, 5, 6, 7, 8],
                    help="the K of the kx3 family")
    ap.add_argument("--hunts", type=int, default=10, help="timed hunts per instance")
    ap.add_argument("--no-old", dest="old", action="store_false",
                    help="leave out the old rollout (slow to evaluate at 24 support)")
    ap.add_argument("--optima", type=Path, default=HERE / "rollout_optima.json",
                    help="cache of the optima (content hash -> solve result)")
    ap.add_argument("--solve-limit", type=float, default=300.0)
    ap.add_argument("--settings", type=json.loads, default={},
                    help="table-rollout's settings as JSON (default: its defaults), e.g. "
                    "'{\"extra3\": 0}'")
    ap.add_argument("--only-table-rollout", dest="only", action="store_true",
                    help="--part time: time table-rollout only (no fast, prob-prox, "
                    "bayes-open-loop baselines)")
    args = ap.parse_args(argv)
    {"cost": run_cost, "time": run_time, "profile": run_profile}[args.part](args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
