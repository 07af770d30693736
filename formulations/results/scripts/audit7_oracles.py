"""The audit's independent reference values against sh_opt, on hunts and TPPs drawn fresh.

    .venv/bin/python formulations/results/scripts/audit7_oracles.py [--seeds 8001 8002 ...]

The references come from ``tests/acceptance/oracles.py``, which imports nothing from
``sh_opt`` (plain recursion over consistent arrangements for the Bayes optimum; every
arrangement run through each paper rule for its exact expected cost; open paths enumerated
for the perfect-information bound; market subsets and orders for the TPP). For each hunt the
script prints the optimum, ``sh_opt.solve``'s value and status, the largest relative
difference over the paper policies' ``evaluate``, and ``sh_opt.bound`` against the optimum;
for each TPP the brute force against ``sh_opt.tpp.solve`` (closed and open). It exits 1 if any
number disagrees (relative 1e-9; the salesman's value may be that of any tied shortest path).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "acceptance"))

import oracles  # noqa: E402

import sh_opt  # noqa: E402
from sh_opt.tpp import read_tpp  # noqa: E402
from sh_opt.tpp import solve as tpp_solve  # noqa: E402

RULES = ["proximity", "probability", "prob-prox", "bayes-open-loop", "offline-optimal"]


def _rel(a: float, b: float) -> float:
    return abs(a - b) / max(1.0, abs(a), abs(b))


def hunts(seeds: list[int]) -> bool:
    ok = True
    print("seed  nodes objs  optimum       solve (status)          max |evaluate - enum|  "
          "salesman  bound <= opt")
    for i, seed in enumerate(seeds):
        n, k = 4 + i % 3, 3 + i % 3
        data = oracles.random_hunt(seed, n_nodes=n, n_objects=k, max_places=2 + i % 2,
                                   asymmetric=i % 2 == 1, multi_node=i % 3 == 2)
        hunt = oracles.hunt_from_dict(data)
        inst = sh_opt.Instance.from_dict(data)
        opt = hunt.optimum()
        res = sh_opt.solve(inst, time_limit=60)
        worst = max(_rel(sh_opt.evaluate(inst, r).expected_cost, hunt.evaluate(r)) for r in RULES)
        sal = sh_opt.evaluate(inst, "salesman").expected_cost
        sal_ok = any(_rel(sal, hunt.evaluate("salesman", t)) <= 1e-9
                     for t in hunt.salesman_orders())
        lb = sh_opt.bound(inst, time_limit=10).lower_bound
        good = (_rel(res.expected_cost, opt) <= 1e-9 and worst <= 1e-9 and sal_ok
                and lb <= opt * (1 + 1e-9))
        ok &= good
        print(f"{seed}  {n:5d} {k:4d}  {opt:12.6f}  {res.expected_cost:12.6f} ({res.status})"
              f"  {worst:10.2e}             {'ok' if sal_ok else 'DIFF':8s}  "
              f"{lb:.6f} {'ok' if lb <= opt * (1 + 1e-9) else 'ABOVE'}"
              f"{'' if good else '   <-- disagreement'}")
    return ok


def tpps(seeds: list[int]) -> bool:
    ok = True
    print("\nseed  markets products cap    brute closed  solve closed  brute open  solve open")
    with tempfile.TemporaryDirectory() as tmp:
        for i, seed in enumerate(seeds):
            m, k, cap = 4 + i % 4, 2 + i % 4, i % 2 == 0
            text, parts = oracles.random_tpp(seed, n_markets=m, n_products=k, capacitated=cap)
            path = Path(tmp) / f"oracle.{seed}.tpp"
            path.write_text(text)
            tpp = read_tpp(path)
            row = [seed, m, k, cap]
            for closed in (True, False):
                want = oracles.tpp_optimum(**parts, closed=closed)
                got = tpp_solve(tpp, open_path=not closed, time_limit=60)
                good = got.status == sh_opt.SolveStatus.OPTIMAL and round(got.cost) == want
                ok &= good
                row += [want, f"{got.cost:g}{'' if good else ' <-- DIFF'}"]
            print("{}  {:7d} {:8d} {!s:5s}  {:12d}  {:>12s}  {:10d}  {:>10s}".format(*row))
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=list(range(8001, 8013)))
    args = ap.parse_args()
    ok = hunts(args.seeds)
    ok &= tpps(args.seeds)
    print("\nall agree" if ok else "\nDISAGREEMENT (see the rows marked)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
