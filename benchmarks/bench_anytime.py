"""Benchmark: the anytime policies (salesman-replan, rollout, mcts) against the paper's
policies, the Bayes optimum and pomdp-py's POUCT, side by side in one run.

    .venv/bin/python benchmarks/bench_anytime.py            # quick run (the README table)
    .venv/bin/python benchmarks/bench_anytime.py --full     # more instances, hunts, sizes
    .venv/bin/python benchmarks/bench_anytime.py --families kx3 --hunts 20 --no-pouct
    .venv/bin/python benchmarks/bench_anytime.py --first-decision   # cold decision times

Families: ``paper10`` (paper rule, 10 nodes, ``instances/generated/paper-n10-s*``); ``kx3``
(K objects x 3 places, K = 4..8, 12-24 support, generated like ``hard-KxS``); ``big``
(12 x 3 and 30 x 3: 36 and 90 support); ``tpp`` (TPP-derived hunts of 50, 100 and, with
``--full``, 250 nodes, as in ``bench_tpp_hunts.py``).

Cost: exact (``sh_opt.evaluate``) where the instance has at most ``--exact-support`` support
nodes, else the mean over the same ``--hunts`` arrangements for every policy (common random
numbers) with a 95% interval, and the paired difference to the best paper policy. Where the
cost is Monte-Carlo, "vs optimum" gives the ratio to the solver's exact value and, in brackets,
the 95% interval of the paired difference to the solver's policy simulated on the same hunts.
Time per decision: ``decision_time_s / visits`` of ``sh_opt.simulate`` over those hunts (each
distinct decision timed once, compile time excluded by a warm-up). Optimum: ``sh_opt.solve`` (exact,
or its incumbent and bound at ``--solve-limit`` seconds). Lower bound on the large families:
the mean perfect-information optimum (``offline-optimal``, covering paths) over the same
arrangements.

POUCT (``pip install -e '.[bench]'``, pomdp-py 1.3.5.1): the hunt as a ``pomdp_py`` POMDP on
the project's instance; its belief is the project's exact :class:`sh_opt.belief.Belief`
(sampled placement by placement), actions are the belief's candidate nodes, the rollout goes
to the nearest true place of an unfound object (as in the peer's ``sh_pouct.py``), and its
planning time per decision is the time per decision measured for ``mcts`` on the same
instance (equal time).
"""

from __future__ import annotations

import argparse
import math
import random
import sys
import time
from pathlib import Path

import numpy as np

import sh_opt
from sh_opt.belief import Belief
from sh_opt.errors import PolicyError
from sh_opt.hunt import found_masks
from sh_opt.policies import get
from sh_opt.simulate import sample_arrangements
from sh_opt.stats import mean_ci, paired_difference

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PAPER = ["proximity", "probability", "prob-prox", "salesman", "bayes-open-loop"]


# ---------------------------------------------------------------------- instances
def kx3(k: int, seed: int) -> sh_opt.Instance:
    """K objects x 3 places on 3K + 1 nodes, disjoint, never at the start (as hard-KxS)."""
    return sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                           seed=seed, name=f"kx3-{k}x3-s{seed}", exclude_start=True,
                           disjoint=True)


def instances(family: str, full: bool) -> list[sh_opt.Instance]:
    seeds = range(2) if full else range(1)
    if family == "paper10":
        return [sh_opt.read(ROOT / f"instances/generated/paper-n10-s{s}.json")
                for s in (range(5) if full else range(3))]
    if family == "kx3":
        return [kx3(k, s) for k in range(4, 9) for s in seeds]
    if family == "big":
        return [kx3(12, s) for s in seeds] + [kx3(30, 0)]
    if family == "tpp":
        sys.path.insert(0, str(HERE))
        from bench_tpp_hunts import make_hunt

        sizes = [(50, 50), (100, 100)] + ([(250, 200)] if full else [])
        return [make_hunt(n, k) for n, k in sizes]
    raise ValueError(f"unknown family {family!r}")


def anytime_policies(support: int) -> dict[str, dict]:
    """Settings of the anytime policies by size (written in formulations/anytime.md)."""
    if support <= 24:
        return {"salesman-replan": {}, "rollout": {"estimator": "open-loop", "prune": 6},
                "mcts": {"n_simulations": 200 if support <= 15 else 100}}
    return {"salesman-replan": {},
            "rollout": {"estimator": "open-loop", "prune": 6},
            "mcts": {"n_simulations": 50 if support <= 40 else 20}}


# ---------------------------------------------------------------------- POUCT
def pouct_costs(inst: sh_opt.Instance, arrangements: np.ndarray, planning_time: float,
                seed: int) -> tuple[np.ndarray, float]:
    """POUCT (pomdp-py) on the same arrangements; mean planning time per decision."""
    import pomdp_py

    cost = inst.cost
    n_obj = inst.n_objects

    class State(pomdp_py.State):
        def __init__(self, node, arr, found):
            self.node, self.arr, self.found = node, arr, found

        def __hash__(self):
            return hash((self.node, self.arr, self.found))

        def __eq__(self, other):
            return isinstance(other, State) and (self.node, self.arr, self.found) == (
                other.node, other.arr, other.found)

    class Go(pomdp_py.Action):
        def __init__(self, v):
            self.v = v

        def __hash__(self):
            return hash(self.v)

        def __eq__(self, other):
            return isinstance(other, Go) and self.v == other.v

    class Seen(pomdp_py.Observation):
        def __init__(self, mask):
            self.mask = mask

        def __hash__(self):
            return hash(self.mask)

        def __eq__(self, other):
            return isinstance(other, Seen) and self.mask == other.mask

    masks_cache: dict = {}

    def seen_at(arr, v):
        fm = masks_cache.get(arr)
        if fm is None:
            fm = masks_cache[arr] = found_masks(inst, arr)
        return fm.get(v, 0)

    full = (1 << n_obj) - 1

    class Transition(pomdp_py.TransitionModel):
        def sample(self, s, a):
            if s.found == full:
                return s
            return State(a.v, s.arr, s.found | seen_at(s.arr, a.v))

    class Observe(pomdp_py.ObservationModel):
        def sample(self, ns, a):
            return Seen(seen_at(ns.arr, a.v))

        def probability(self, o, ns, a):
            return 1.0 if o.mask == seen_at(ns.arr, a.v) else 0.0

    class Reward(pomdp_py.RewardModel):
        def sample(self, s, a, ns):
            return 0.0 if s.found == full else -float(cost[s.node, a.v])

    root_belief = Belief.prior(inst)
    cand_cache: dict = {}

    def candidates(history) -> list[int]:
        """The exact belief's candidates after the history (replayed once, memoised)."""
        key = tuple((a.v, o.mask) for a, o in history)
        hit = cand_cache.get(key)
        if hit is None:
            b = start_belief[0]
            try:
                for v, m in key:
                    b = b.observe_mask(v, m)
                hit = [int(n) for n in b.candidates]
            except Exception:  # noqa: BLE001 - an impossible history in the tree
                hit = []
            cand_cache[key] = hit
        return hit

    class Pi(pomdp_py.RolloutPolicy):
        def get_all_actions(self, state=None, history=None):
            c = candidates(history or ())
            return [Go(v) for v in c] or [Go(inst.start)]

        def rollout(self, state, history=None):
            best, bc = None, math.inf
            for k in range(n_obj):
                if state.found >> k & 1:
                    continue
                for v in inst.objects[k].placements[state.arr[k]].nodes:
                    if cost[state.node, v] < bc and v != state.node:
                        best, bc = v, cost[state.node, v]
            return Go(best if best is not None else inst.start)

        def sample(self, state):
            return random.choice(self.get_all_actions())

    class ExactBelief(pomdp_py.GenerativeDistribution):
        def __init__(self, belief):
            self.b = belief
            self.rng = np.random.default_rng(seed)

        def random(self):
            b = self.b
            arr = []
            for k in range(n_obj):
                post = b.posterior(k)
                if b.found >> k & 1 or post.sum() <= 0:
                    arr.append(0)
                else:
                    arr.append(int(self.rng.choice(len(post), p=post / post.sum())))
            return State(b.node, tuple(arr), b.found)

        def mpe(self):
            return self.random()

    out = np.empty(len(arrangements))
    spent, decisions = 0.0, 0
    start_belief = [root_belief]
    random.seed(seed)
    for h, arr in enumerate(arrangements.tolist()):
        arr = tuple(int(j) for j in arr)
        fm = found_masks(inst, arr)
        b = root_belief.observe_mask(inst.start, fm.get(inst.start, 0))
        start_belief[0] = b
        cand_cache.clear()
        true = State(b.node, arr, b.found)
        agent = pomdp_py.Agent(ExactBelief(b), Pi(), Transition(), Observe(), Reward())
        env = pomdp_py.Environment(true, Transition(), Reward())
        planner = pomdp_py.POUCT(max_depth=inst.n_nodes + 1, discount_factor=1.0,
                                 planning_time=planning_time, num_sims=-1,
                                 exploration_const=float(np.max(cost[np.isfinite(cost)])),
                                 rollout_policy=agent.policy_model)
        total = 0.0
        while not b.done:
            t0 = time.perf_counter()
            a = planner.plan(agent)
            spent += time.perf_counter() - t0
            decisions += 1
            if a.v == b.node or a.v not in set(b.candidates.tolist()):
                a = Go(int(b.candidates[np.argmin(cost[b.node, b.candidates])]))
            total += float(cost[b.node, a.v])
            env.state_transition(a, execute=True)
            o = Seen(seen_at(arr, a.v))
            agent.update_history(a, o)
            planner.update(agent, a, o)
            b = b.observe_mask(a.v, o.mask)
            agent.set_belief(ExactBelief(b))
        out[h] = total
    return out, spent / max(decisions, 1)


# ---------------------------------------------------------------------- measuring
def measure(inst, name, params, arrs, exact):
    """(expected cost or MC mean, ci half-width or 0, per-hunt costs, ms per decision)."""
    pol = get(name, **params)
    pol.prepare(inst)
    df = sh_opt.simulate(inst, [pol], arrangements=arrs)
    ms = 1e3 * float(df.decision_time_s.sum()) / max(1, int(df.visits.sum()))
    costs = df.cost.to_numpy()
    if exact:
        ev = sh_opt.evaluate(inst, get(name, **params), distribution=False)
        return ev.expected_cost, 0.0, costs, ms
    mean, _, _, lo, hi = mean_ci(costs)
    return mean, (hi - lo) / 2 if np.isfinite(hi) else math.nan, costs, ms


def warm_up() -> None:
    """Compile every numba kernel once (compile time stays out of the timings)."""
    inst = kx3(3, 0)
    for name in ["salesman-replan", "rollout", "mcts", "bayes-open-loop"]:
        sh_opt.evaluate(inst, name, distribution=False)
    sh_opt.evaluate(inst, get("rollout", estimator="open-loop"), distribution=False)
    sh_opt.solve(inst)


def first_decisions(sizes=(4, 5, 6, 8), runs: int = 5) -> None:
    """Cold first decision (fresh ``prepare`` each run), median of ``runs``, K x 3 hunts."""
    import statistics

    specs = [("bayes-open-loop", {}), ("salesman-replan", {}),
             ("rollout", {"estimator": "open-loop", "prune": 6}),
             ("mcts", {"n_simulations": 100}), ("mcts", {"n_simulations": 200})]
    print("| support | policy | first decision, median (ms) |\n|---:|---|---:|")
    for k in sizes:
        inst = kx3(k, 0)
        b = Belief.prior(inst).observe_mask(inst.start, 0)
        for name, kw in specs:
            ts: list[float] = []
            try:
                for _ in range(runs):
                    pol = get(name, **kw)
                    pol.prepare(inst)
                    t0 = time.perf_counter()
                    pol.choose(b)
                    ts.append(time.perf_counter() - t0)
                txt = f"{1e3 * statistics.median(ts):.1f}"
            except PolicyError:
                txt = "refused"
            print(f"| {3 * k} | {name} {kw or ''} | {txt} |", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--full", action="store_true", help="more instances, hunts and sizes")
    ap.add_argument("--families", nargs="+", default=["paper10", "kx3", "big", "tpp"])
    ap.add_argument("--hunts", type=int, default=None,
                    help="Monte-Carlo hunts (30 quick / 100 full; a sixth above 24 support)")
    ap.add_argument("--pouct-max-support", type=int, default=50,
                    help="run POUCT only up to this many support nodes")
    ap.add_argument("--exact-support", type=int, default=15,
                    help="exact evaluation up to this many support nodes")
    ap.add_argument("--solve-limit", type=float, default=None,
                    help="time limit of sh_opt.solve in s (default 20 quick / 60 full)")
    ap.add_argument("--lb-time-limit", type=float, default=30.0)
    ap.add_argument("--no-pouct", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first-decision", action="store_true",
                    help="only time the cold first decision on K x 3 hunts (K = 4, 5, 6, 8)")
    args = ap.parse_args(argv)
    if args.first_decision:
        warm_up()
        first_decisions()
        return 0
    hunts = args.hunts or (100 if args.full else 30)
    solve_limit = args.solve_limit or (60.0 if args.full else 20.0)
    warm_up()
    print("| family | instance | support | policy | cost | ± 95% | vs best paper | "
          "vs optimum / LB | ms per decision |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|", flush=True)
    for family in args.families:
        for inst in instances(family, args.full):
            support = len(inst.support - {inst.start})
            exact = support <= args.exact_support
            n = hunts if support <= 24 else max(5, hunts // 6)
            arrs = sample_arrangements(inst, n, args.seed)
            rows = []
            for name in PAPER:
                try:
                    rows.append((name, *measure(inst, name, {}, arrs, exact)))
                except PolicyError:
                    rows.append((name, math.nan, math.nan, None, math.nan))
            for name, params in anytime_policies(support).items():
                label = name if not params else f"{name} {params}"
                rows.append((label, *measure(inst, name, params, arrs, exact)))
            ref, ref_txt = None, ""
            if support <= 24:
                t0 = time.perf_counter()
                res = sh_opt.solve(inst, time_limit=solve_limit)
                status = res.status.value
                ref = res.expected_cost
                ref_txt = "optimum" if status == "optimal" else f"incumbent ({status})"
                took = time.perf_counter() - t0
                ref_costs = None
                if not exact:  # the solver's policy on the same hunts: paired comparisons
                    ref_costs = sh_opt.simulate(inst, [res.policy], arrangements=arrs
                                                ).cost.to_numpy()
                rows.append((f"Bayes optimum: {ref_txt}, bound {res.lower_bound:.1f}, "
                             f"{took:.1f} s", ref, 0.0, ref_costs, math.nan))
            else:
                sys.path.insert(0, str(HERE))
                from bench_tpp_hunts import lower_bound

                lbs, *_ = lower_bound(inst, arrs, args.lb_time_limit)
                ref = float(np.mean(lbs))
                ref_txt = "LB"
                rows.append(("offline-optimal (LB, same hunts)", ref, 0.0, lbs, math.nan))
            if not args.no_pouct and support <= args.pouct_max_support:
                mcts_ms = next(r[4] for r in rows if r[0].startswith("mcts"))
                costs, t = pouct_costs(inst, arrs, mcts_ms / 1e3, args.seed)
                mean, _, _, lo, hi = mean_ci(costs)
                rows.append((f"POUCT (pomdp-py, {mcts_ms:.0f} ms)", mean, (hi - lo) / 2,
                             costs, 1e3 * t))
            paper = [r for r in rows if r[0] in PAPER and np.isfinite(r[1])]
            best = min(paper, key=lambda r: r[1])
            for label, cost_, half, costs, ms in rows:
                vs_best = f"{cost_ / best[1] - 1:+.1%}" if np.isfinite(cost_) else "—"
                if label.startswith("POUCT"):
                    mc = next(r for r in rows if r[0].startswith("mcts"))
                    d, lo, hi, _, _ = paired_difference(costs, mc[3])
                    vs_best += f"; vs mcts, same hunts: [{lo / mc[1]:+.1%}, {hi / mc[1]:+.1%}]"
                elif costs is not None and best[3] is not None and not exact and \
                        label != best[0] and "LB" not in label:
                    d, lo, hi, _, _ = paired_difference(costs, best[3])
                    vs_best += f" [{lo / best[1]:+.1%}, {hi / best[1]:+.1%}]"
                vs_ref = f"{cost_ / ref - 1:+.2%}" if ref and np.isfinite(cost_) else "—"
                opt_row = rows[-2] if rows[-1][0].startswith("POUCT") else rows[-1]
                if (not exact and costs is not None and opt_row[3] is not None
                        and label != opt_row[0] and opt_row[0].startswith("Bayes")):
                    _, lo, hi, _, _ = paired_difference(costs, opt_row[3])
                    vs_ref += f" [{lo / ref:+.1%}, {hi / ref:+.1%}]"
                ci = "exact" if exact and "POUCT" not in label else (
                    f"{half:.0f}" if np.isfinite(half) else "—")
                print(f"| {family} | {inst.name} | {support} | {label} | "
                      f"{cost_:.1f} | {ci} | {vs_best} | {vs_ref} | "
                      f"{ms:.2f} |".replace("nan", "—"), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
