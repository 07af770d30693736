"""Benchmark: the anytime policies (salesman-replan, rollout, mcts) against the paper's
policies, the Bayes optimum or a lower bound, and pomdp-py's POUCT, side by side in one run.

    .venv/bin/python benchmarks/bench_anytime.py --families paper10 kx3 --only paper 4x3 5x3 6x3
    .venv/bin/python benchmarks/bench_anytime.py --families kx3 --only 7x3 8x3  # one chunk each:
    .venv/bin/python benchmarks/bench_anytime.py --families big36 big90     # every family the
    .venv/bin/python benchmarks/bench_anytime.py --families tpp50 tpp100    # issue names, each
    .venv/bin/python benchmarks/bench_anytime.py --families tpp250          # under 10 minutes
    .venv/bin/python benchmarks/bench_anytime.py --first-decision   # cold decision times
    .venv/bin/python benchmarks/bench_anytime.py --decision-times tpp250 --big-hunts 2
    .venv/bin/python benchmarks/bench_anytime.py --residual-sizes tpp100   # end-game sizes
    .venv/bin/python benchmarks/bench_anytime.py --families tpp100 --no-pouct \\
        --mcts-params '{"endgame_support": 16}'                          # an mcts option
    .venv/bin/python benchmarks/bench_anytime.py --families tpp100 --seeds 0 1 \\
        --compare '{"root_rollout": 4}'      # mcts settings, paired with the default

Families: ``paper10`` (paper rule, 10 nodes, ``instances/generated/paper-n10-s*``); ``kx3``
(K objects x 3 places, K = 4..8, 12-24 support, generated like ``hard-KxS``); ``big36`` and
``big90`` (12 x 3 and 30 x 3: 36 and 90 support; ``big`` is both); ``tpp50``, ``tpp100``,
``tpp250`` (TPP-derived hunts of 50, 100 and 250 nodes as in ``bench_tpp_hunts.py``: 48, 86
and 155 support; ``tpp`` is all three); ``tpp100-2``, ``tpp100-3``: the same conversion of
``EEuclideo.100.100.2.tpp`` / ``.3.tpp`` (``../shared/tpplib/bench/``; 81 and 86 support), the
two more 100-node maps of mcts7. ``--full`` adds seeds.

Cost: exact (``sh_opt.evaluate``) where the instance has at most ``--exact-support`` support
nodes, else the mean over the same arrangements for every policy (common random numbers:
``--hunts`` up to 24 support, ``--big-hunts`` beyond) with a 95% interval, and the paired
difference to the best paper policy (proximity, probability, prob-prox, salesman,
bayes-open-loop) on the same hunts. Where the cost is Monte-Carlo, "vs optimum" gives the ratio
to the solver's exact value and, in brackets, the 95% interval of the paired difference to the
solver's policy simulated on the same hunts. Time per decision: ``decision_time_s / visits``
of ``sh_opt.simulate`` over those hunts (compile time excluded by a warm-up). Optimum:
``sh_opt.solve`` (exact, or its incumbent and bound at ``--solve-limit`` seconds). Lower bound
beyond 24 support: the mean perfect-information optimum (``offline-optimal``, covering paths)
over the same arrangements (the ``sh_opt.bound`` idea, on the hunts actually run).

POUCT (``pip install -e '.[bench]'``, pomdp-py 1.3.5.1): the hunt as a ``pomdp_py`` POMDP on
the project's instance; its belief is the project's exact :class:`sh_opt.belief.Belief`
(sampled by inverse CDF, all objects at once), actions are the belief's candidate nodes, the
rollout goes to the nearest true place of an unfound object (as in the peer's
``sh_pouct.py``), and its planning time per decision is the time per decision measured for
``mcts`` on the same instance and hunts (equal wall time; the larger of the mean over all hunts
and the mean over one hunt with a freshly prepared ``mcts``, see :func:`fresh_ms`), on every
family.

At the end the script prints one summary row per instance (the README table): best paper
policy, mcts and POUCT with 95% intervals, the paired intervals (mcts vs best paper, POUCT vs
mcts), time per decision, the optimum or lower bound and mcts's gap to it, ``uptime`` and the
run's CPU time.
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

#: Settings added to every ``mcts`` row (``--mcts-params JSON``: measure an option).
MCTS_EXTRA: dict = {}


# ---------------------------------------------------------------------- instances
def kx3(k: int, seed: int) -> sh_opt.Instance:
    """K objects x 3 places on 3K + 1 nodes, disjoint, never at the start (as hard-KxS)."""
    return sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                           seed=seed, name=f"kx3-{k}x3-s{seed}", exclude_start=True,
                           disjoint=True)


FAMILIES = {"big": ["big36", "big90"], "tpp": ["tpp50", "tpp100", "tpp250"]}


def instances(family: str, full: bool) -> list[sh_opt.Instance]:
    """The instances of one family (see the module docstring)."""
    seeds = range(2) if full else range(1)
    if family == "paper10":
        return [sh_opt.read(ROOT / f"instances/generated/paper-n10-s{s}.json")
                for s in (range(5) if full else range(3))]
    if family == "kx3":
        return [kx3(k, s) for k in range(4, 9) for s in seeds]
    if family == "big36":
        return [kx3(12, s) for s in seeds]
    if family == "big90":
        return [kx3(30, s) for s in seeds]
    if family in ("tpp50", "tpp100", "tpp250"):
        sys.path.insert(0, str(HERE))
        from bench_tpp_hunts import make_hunt

        n = int(family[3:])
        return [make_hunt(n, {50: 50, 100: 100, 250: 200}[n])]
    if family in ("tpp100-2", "tpp100-3"):
        sys.path.insert(0, str(HERE))
        from bench_tpp_hunts import make_hunt

        return [make_hunt(100, 100, f"EEuclideo.100.100.{family[-1]}.tpp")]
    raise ValueError(f"unknown family {family!r}; expected one of paper10, kx3, big36, big90, "
                     "big, tpp50, tpp100, tpp250, tpp, tpp100-2, tpp100-3")


def anytime_policies(support: int) -> dict[str, dict]:
    """Settings of the anytime policies by size (written in formulations/anytime.md).

    Up to 24 support: ``mcts`` with its ``open-loop`` leaves (the default there) and 200
    simulations (100 above 15); beyond, ``mcts``'s default ``plan`` leaves, 200 simulations
    (100 above 100 support: a hunt of 155 support makes about 140 decisions); beyond 60
    support ``mcts``'s default has no tree (``mcts.FOLLOW_SUPPORT``), so the simulations
    there are not used.
    ``table-rollout`` (its defaults) up to 24 support, its ``max_support``.
    ``rollout`` (open-loop estimate, 6 candidates) only up to 40 support: it took 1.5 s per
    decision at 90 (README).
    """
    out: dict[str, dict] = {"salesman-replan": {}}
    if support <= 24:
        out["table-rollout"] = {}
    if support <= 40:
        out["rollout"] = {"estimator": "open-loop", "prune": 6}
    if support <= 24:
        out["mcts"] = {"n_simulations": 200 if support <= 15 else 100}
    else:
        out["mcts"] = {"n_simulations": 200 if support <= 100 else 100}
    out["mcts"].update(MCTS_EXTRA)
    return out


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

    tables = inst.tables
    first = np.asarray(tables.first)

    class ExactBelief(pomdp_py.GenerativeDistribution):
        """The exact belief; a state drawn by inverse CDF for all objects at once."""

        def __init__(self, belief):
            self.b = belief
            self.rng = rng
            post = belief.placement_posterior
            # object k's placements occupy [k, k + 1) of a global cumulative scale
            within = np.cumsum(post) - np.repeat(np.cumsum(post)[first] - post[first],
                                                 np.diff(np.append(first, len(post))))
            self.scale = tables.obj + within
            self.live = post > 0
            self.is_found = np.array([bool(belief.found >> k & 1) for k in range(n_obj)])

        def random(self):
            b = self.b
            pos = np.searchsorted(self.scale, np.arange(n_obj) + self.rng.random(n_obj),
                                  side="right")
            pos = np.minimum(pos, len(self.scale) - 1)
            bad = ((tables.obj[pos] != np.arange(n_obj)) | ~self.live[pos]) & ~self.is_found
            arr = pos - first
            arr[self.is_found] = 0
            for k in np.flatnonzero(bad).tolist():  # rounding at a segment's end: last live
                arr[k] = int(np.flatnonzero(self.live[first[k]:first[k] + n_pl[k]])[-1])
            return State(b.node, tuple(arr.tolist()), b.found)

        def mpe(self):
            return self.random()

    n_pl = [len(o.placements) for o in inst.objects]
    rng = np.random.default_rng(seed)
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


def fresh_ms(inst, params, arrs) -> float:
    """ms per decision of a freshly prepared ``mcts`` on ``arrs`` (no decision memoised yet).

    ``mcts`` with a simulation budget decides each belief once per prepared policy, so over
    many hunts its mean time per decision counts repeated beliefs at ~0 ms; POUCT gets the
    larger of that mean and this one (every decision searched), so it is never given less
    time than ``mcts`` spends on a decision it actually searches.
    """
    pol = get("mcts", **params)
    pol.prepare(inst)
    df = sh_opt.simulate(inst, [pol], arrangements=arrs)
    return 1e3 * float(df.decision_time_s.sum()) / max(1, int(df.visits.sum()))


def warm_up() -> None:
    """Compile every numba kernel once (compile time stays out of the timings)."""
    inst = kx3(3, 0)
    for name in ["salesman-replan", "rollout", "mcts", "bayes-open-loop"]:
        sh_opt.evaluate(inst, name, distribution=False)
    sh_opt.evaluate(inst, get("rollout", estimator="open-loop"), distribution=False)
    sh_opt.evaluate(inst, "table-rollout", distribution=False)  # mcts's end-game runs it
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


def decision_times(family: str, hunts: int) -> None:
    """Every decision of the default ``mcts`` (the benchmark's settings, with
    ``--mcts-params``) on ``hunts`` hunts of ``family``'s first instance, freshly prepared:
    wall and CPU mean, median, p95, max (ms)."""
    inst = instances(family, False)[0]
    support = len(inst.support - {inst.start})
    params = anytime_policies(support)["mcts"]
    pol = get("mcts", **params)
    t0 = time.perf_counter()
    pol.prepare(inst)
    prep = time.perf_counter() - t0
    wall, cpu = [], []
    for arr in sample_arrangements(inst, hunts, 0):
        fm = found_masks(inst, tuple(int(j) for j in arr))
        b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
        while not b.done:
            w0, c0 = time.perf_counter(), time.process_time()
            a = pol.choose(b)
            wall.append(1e3 * (time.perf_counter() - w0))
            cpu.append(1e3 * (time.process_time() - c0))
            b = b.observe_mask(a, fm.get(a, 0))
    w, c = np.array(wall), np.array(cpu)
    print(f"{family} ({support} support) mcts {params}: prepare {prep:.1f} s; {len(w)} "
          f"decisions; wall ms mean {w.mean():.0f} median {np.median(w):.0f} p95 "
          f"{np.percentile(w, 95):.0f} max {w.max():.0f}; CPU ms mean {c.mean():.0f} median "
          f"{np.median(c):.0f} p95 {np.percentile(c, 95):.0f} max {c.max():.0f}", flush=True)


def residual_sizes(family: str, hunts: int, policy: str = "salesman-replan",
                   limits=(12, 16, 20, 24, 30)) -> None:
    """Sizes of the residual hunts along ``policy``'s hunts of ``family``'s instance: at the
    first decision with at most E candidates, the unfound objects and the residual's objects
    once the certain ones at one node are merged (``sh_opt.policies._endgame``), the share of
    the hunt's decisions left, and how many decisions of all hunts have at most E candidates."""
    from sh_opt.policies._endgame import residual_instance

    inst = instances(family, False)[0]
    pol = get(policy)
    pol.prepare(inst)
    runs = []
    for arr in sample_arrangements(inst, hunts, 0):
        fm = found_masks(inst, tuple(int(j) for j in arr))
        b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
        seq = []
        while not b.done:
            seq.append(b)
            a = pol.choose(b)
            b = b.observe_mask(a, fm.get(a, 0))
        runs.append(seq)
    n_all = sum(len(s) for s in runs)
    print(f"{family}: {hunts} hunts of {policy}, {n_all} decisions")
    print("| E | decisions with <= E candidates | unfound objects at the first (mean, range) | "
          "merged objects (mean, range) | decisions left (mean) |\n|---:|---:|---|---|---:|")
    for lim in limits:
        unf, obj, left = [], [], []
        for seq in runs:
            i = next((i for i, b in enumerate(seq) if len(b.candidates) <= lim), None)
            if i is None:
                continue
            unf.append(len(seq[i].unfound))
            obj.append(residual_instance(seq[i])[0].n_objects)
            left.append(len(seq) - i)
        n_le = sum(len(b.candidates) <= lim for s in runs for b in s)
        print(f"| {lim} | {n_le} of {n_all} | {np.mean(unf):.1f} ({min(unf)}-{max(unf)}) | "
              f"{np.mean(obj):.1f} ({min(obj)}-{max(obj)}) | {np.mean(left):.1f} |",
              flush=True)


def compare(families: list[str], variants: list[dict], hunts: int, seeds: list[int]) -> None:
    """Paired comparison of ``mcts`` settings on the same hunts (no paper policies but
    ``salesman``, no bound): for each family's first instance and each seed, the default
    ``mcts`` of the benchmark (:func:`anytime_policies`) and the default with each of
    ``variants`` applied, on ``sample_arrangements(inst, hunts, seed)``; one row per setting:
    mean over all seeds' hunts, paired 95% interval of the per-hunt difference to
    ``salesman`` and to the default (fractions of the reference's mean), ms per decision
    (``decision_time_s / visits``). Costs are deterministic (every setting here is a function
    of the belief key), so only the times depend on the load."""
    for family in families:
        inst = instances(family, False)[0]
        support = len(inst.support - {inst.start})
        base = {k: v for k, v in anytime_policies(support)["mcts"].items()
                if k not in MCTS_EXTRA}
        rows: dict[str, list] = {}
        settings = [("salesman", "salesman", {}), ("mcts default", "mcts", base)]
        settings += [(f"mcts {v}", "mcts", {**base, **v}) for v in variants]
        for label, name, params in settings:
            costs, dec, visits = [], 0.0, 0
            for seed in seeds:
                pol = get(name, **params)
                pol.prepare(inst)
                df = sh_opt.simulate(inst, [pol],
                                     arrangements=sample_arrangements(inst, hunts, seed))
                costs.extend(df.cost.tolist())
                dec += float(df.decision_time_s.sum())
                visits += int(df.visits.sum())
            rows[label] = [np.array(costs), 1e3 * dec / max(visits, 1)]
        sal, dflt = rows["salesman"][0], rows["mcts default"][0]
        for label, (costs, ms) in rows.items():
            txt = f"| {family} | seeds {seeds} x {hunts} | {label} | {costs.mean():.1f} |"
            if label != "salesman":
                d, lo, hi = rel_ci(costs, sal, sal.mean())
                txt += f" {d:+.2%} [{lo:+.2%}, {hi:+.2%}] |"
            else:
                txt += " — |"
            if label.startswith("mcts {"):
                d, lo, hi = rel_ci(costs, dflt, dflt.mean())
                txt += f" {d:+.2%} [{lo:+.2%}, {hi:+.2%}] |"
            else:
                txt += " — |"
            print(txt + f" {ms:.0f} |", flush=True)


def uptime() -> str:
    """The load line of ``uptime`` (the machine is shared: every number needs it)."""
    import subprocess

    try:
        return subprocess.run(["uptime"], capture_output=True, text=True, check=False
                              ).stdout.strip()
    except OSError:  # pragma: no cover - no uptime binary
        return "uptime not available"


def rel_ci(a: np.ndarray, b: np.ndarray, ref: float) -> tuple[float, float, float]:
    """Paired mean difference ``a - b`` and its 95% interval, as fractions of ``ref``."""
    d, lo, hi, _, _ = paired_difference(a, b)
    return d / ref, lo / ref, hi / ref


def run_instance(family: str, inst: sh_opt.Instance, args) -> dict:
    """Measure every policy on one instance; print its detail rows; return its summary."""
    support = len(inst.support - {inst.start})
    exact = support <= args.exact_support
    n = args.hunts if support <= 24 else args.big_hunts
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
    ref, ref_txt, ref_costs = None, "", None
    if support <= 24:
        t0 = time.perf_counter()
        res = sh_opt.solve(inst, time_limit=args.solve_limit)
        status = res.status.value
        ref = res.expected_cost
        ref_txt = "optimum" if status == "optimal" else f"incumbent ({status})"
        lower = res.lower_bound
        took = time.perf_counter() - t0
        if not exact:  # the solver's policy on the same hunts: paired comparisons
            ref_costs = sh_opt.simulate(inst, [res.policy], arrangements=arrs).cost.to_numpy()
        rows.append((f"Bayes optimum: {ref_txt}, bound {res.lower_bound:.1f}, {took:.1f} s",
                     ref, 0.0, ref_costs, math.nan))
    else:
        sys.path.insert(0, str(HERE))
        from bench_tpp_hunts import lower_bound

        lbs, *_ = lower_bound(inst, arrs, args.lb_time_limit)
        ref = lower = float(np.mean(lbs))
        ref_txt = "LB"
        ref_costs = lbs
        rows.append(("offline-optimal (LB, same hunts)", ref, 0.0, lbs, math.nan))
    mc = next(r for r in rows if r[0].startswith("mcts"))
    pouct = None
    if not args.no_pouct and (args.pouct_max_support is None
                              or support <= args.pouct_max_support):
        budget = max(mc[4], fresh_ms(inst, anytime_policies(support)["mcts"], arrs[:1]))
        costs, t = pouct_costs(inst, arrs, budget / 1e3, args.seed)
        mean, _, _, lo, hi = mean_ci(costs)
        pouct = (f"POUCT (pomdp-py, {budget:.0f} ms)", mean, (hi - lo) / 2, costs, 1e3 * t)
        rows.append(pouct)
    paper = [r for r in rows if r[0] in PAPER and np.isfinite(r[1])]
    best = min(paper, key=lambda r: r[1])
    opt_row = next(r for r in rows if r[0].startswith(("Bayes", "offline")))
    for label, cost_, half, costs, ms in rows:
        vs_best = f"{cost_ / best[1] - 1:+.1%}" if np.isfinite(cost_) else "—"
        if label.startswith("POUCT"):
            _, lo, hi = rel_ci(costs, mc[3], mc[1])
            vs_best += f"; vs mcts, same hunts: [{lo:+.1%}, {hi:+.1%}]"
        elif costs is not None and best[3] is not None and not exact and \
                label != best[0] and "LB" not in label:
            _, lo, hi = rel_ci(costs, best[3], best[1])
            vs_best += f" [{lo:+.1%}, {hi:+.1%}]"
        vs_ref = f"{cost_ / ref - 1:+.2%}" if ref and np.isfinite(cost_) else "—"
        if (not exact and costs is not None and opt_row[3] is not None
                and label != opt_row[0] and opt_row[0].startswith("Bayes")):
            _, lo, hi = rel_ci(costs, opt_row[3], ref)
            vs_ref += f" [{lo:+.1%}, {hi:+.1%}]"
        ci = "exact" if exact and "POUCT" not in label else (
            f"{half:.0f}" if np.isfinite(half) else "—")
        print(f"| {family} | {inst.name} | {support} | {label} | "
              f"{cost_:.1f} | {ci} | {vs_best} | {vs_ref} | "
              f"{ms:.2f} |".replace("nan", "—"), flush=True)
    out = {"family": family, "instance": inst.name, "support": support, "hunts": n,
           "exact": exact, "best": best, "mcts": mc, "pouct": pouct, "ref": ref,
           "ref_txt": ref_txt, "lower": lower}
    if not exact and best[3] is not None:
        out["mcts_vs_best"] = rel_ci(mc[3], best[3], best[1])
    if pouct is not None:
        out["pouct_vs_mcts"] = rel_ci(pouct[3], mc[3], mc[1])
    return out


def _cost(row, exact: bool) -> str:
    if exact and not row[0].startswith("POUCT"):
        return f"{row[1]:.1f} (exact)"
    return f"{row[1]:.1f} ± {row[2]:.0f}"


def summary(rows: list[dict]) -> None:
    """One row per instance: the README table of ``formulations/results/anytime-mcts.md``."""
    print("\n| family | instance | support | hunts | best paper policy | mcts | ms per "
          "decision | mcts vs best paper, paired 95% | POUCT, same time | POUCT vs mcts, "
          "paired 95% | optimum / LB | mcts gap to it |")
    print("|---|---|---:|---:|---|---|---:|---|---|---|---|---:|")
    for r in rows:
        best, mc, po = r["best"], r["mcts"], r["pouct"]
        if "mcts_vs_best" in r:
            d, lo, hi = r["mcts_vs_best"]
            vs = f"{d:+.1%} [{lo:+.1%}, {hi:+.1%}]"
        else:
            vs = f"{mc[1] / best[1] - 1:+.2%} (exact)"
        if po is not None:
            d, lo, hi = r["pouct_vs_mcts"]
            po_txt, po_vs = _cost(po, False), f"{d:+.1%} [{lo:+.1%}, {hi:+.1%}]"
        else:
            po_txt = po_vs = "not run"
        ref = (f"{r['ref_txt']} {r['ref']:.1f}" + (f" (bound {r['lower']:.1f})"
               if r["ref_txt"] != "LB" and r["lower"] < r["ref"] - 1e-6 else ""))
        gap = f"{mc[1] / r['lower'] - 1:+.1%}"
        print(f"| {r['family']} | {r['instance']} | {r['support']} | {r['hunts']} | "
              f"{best[0]} {_cost(best, r['exact'])} | {_cost(mc, r['exact'])} | {mc[4]:.1f} | "
              f"{vs} | {po_txt} | {po_vs} | {ref} | {gap} |", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--full", action="store_true", help="more instances (seeds)")
    ap.add_argument("--families", nargs="+", default=["paper10", "kx3", "big", "tpp"])
    ap.add_argument("--hunts", type=int, default=30,
                    help="Monte-Carlo hunts up to 24 support (default 30)")
    ap.add_argument("--big-hunts", type=int, default=12,
                    help="Monte-Carlo hunts beyond 24 support (default 12)")
    ap.add_argument("--pouct-max-support", type=int, default=None,
                    help="run POUCT only up to this many support nodes (default: everywhere)")
    ap.add_argument("--exact-support", type=int, default=15,
                    help="exact evaluation up to this many support nodes")
    ap.add_argument("--solve-limit", type=float, default=20.0,
                    help="time limit of sh_opt.solve in s")
    ap.add_argument("--lb-time-limit", type=float, default=30.0)
    ap.add_argument("--only", nargs="+", default=None,
                    help="only the instances whose name contains one of these strings "
                         "(to split a family into chunks under 10 minutes)")
    ap.add_argument("--no-pouct", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--residual-sizes", metavar="FAMILY", default=None,
                    help="only print the residual hunts' sizes along salesman-replan's hunts "
                         "of FAMILY's instance (--big-hunts hunts)")
    ap.add_argument("--mcts-params", default=None, metavar="JSON",
                    help='settings added to every mcts row, e.g. \'{"endgame_support": 16}\'')
    ap.add_argument("--first-decision", action="store_true",
                    help="only time the cold first decision on K x 3 hunts (K = 4, 5, 6, 8)")
    ap.add_argument("--decision-times", metavar="FAMILY", default=None,
                    help="only time every decision of the default mcts on --big-hunts hunts "
                         "of FAMILY's instance (median, p95, max)")
    ap.add_argument("--compare", nargs="+", metavar="JSON", default=None,
                    help="only compare mcts settings (JSON objects applied to the default) "
                         "with the default and salesman on --big-hunts hunts per --seeds "
                         "seed of each --families family (paired)")
    ap.add_argument("--seeds", nargs="+", type=int, default=None,
                    help="arrangement seeds of --compare (default: --seed)")
    args = ap.parse_args(argv)
    if args.compare:
        import json

        variants = []
        for text in args.compare:
            try:
                v = json.loads(text)
            except json.JSONDecodeError as err:
                ap.error(f"--compare: not JSON ({err})")
            if not isinstance(v, dict):
                ap.error(f"--compare: expected JSON objects, got {text!r}")
            variants.append(v)
        print(f"start: {uptime()}", flush=True)
        warm_up()
        print("| family | hunts | setting | mean cost | vs salesman, paired 95% | "
              "vs default mcts, paired 95% | ms per decision |")
        print("|---|---|---|---:|---|---|---:|", flush=True)
        compare([f for fam in args.families for f in FAMILIES.get(fam, [fam])], variants,
                args.big_hunts, args.seeds or [args.seed])
        print(f"end: {uptime()}", flush=True)
        return 0
    if args.residual_sizes:
        residual_sizes(args.residual_sizes, args.big_hunts)
        return 0
    if args.mcts_params:
        import json

        try:
            extra = json.loads(args.mcts_params)
        except json.JSONDecodeError as err:
            ap.error(f"--mcts-params: not JSON ({err})")
        if not isinstance(extra, dict):
            ap.error(f"--mcts-params: expected a JSON object, got {args.mcts_params!r}")
        MCTS_EXTRA.update(extra)
    print(f"start: {uptime()}", flush=True)
    cpu0 = time.process_time()
    if args.decision_times:
        warm_up()
        decision_times(args.decision_times, args.big_hunts)
        print(f"end: {uptime()}", flush=True)
        return 0
    if args.first_decision:
        warm_up()
        first_decisions()
        return 0
    families = [f for fam in args.families for f in FAMILIES.get(fam, [fam])]
    todo = [(fam, inst) for fam in families for inst in instances(fam, args.full)
            if args.only is None or any(o in inst.name for o in args.only)]
    warm_up()
    print("| family | instance | support | policy | cost | ± 95% | vs best paper | "
          "vs optimum / LB | ms per decision |")
    print("|---|---|---:|---|---:|---:|---:|---:|---:|", flush=True)
    summaries = [run_instance(fam, inst, args) for fam, inst in todo]
    summary(summaries)
    print(f"\nend: {uptime()}; CPU {time.process_time() - cpu0:.0f} s (this process)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
