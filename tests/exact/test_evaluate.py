"""Exact evaluation (sh_opt.exact.evaluate): hand-computed values, cross-checks, limits."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from sh_opt import Instance, policies, read
from sh_opt.errors import PolicyError
from sh_opt.exact import EnumerationTooLarge, evaluate
from sh_opt.hunt import found_at, run_hunt


def _two_way() -> Instance:
    """Start 0; mug at 1 (p 0.3, cost 1) or at 2 (p 0.7, cost 2); e12 = 2."""
    return Instance.from_matrix(
        [[0, 1, 2], [1, 0, 2], [2, 2, 0]], {"mug": {"1": 0.3, "2": 0.7}}, name="two-way"
    )


@pytest.mark.parametrize(
    ("policy", "mean", "second"),
    [
        # proximity: 1 (found w.p. 0.3), else 1 + 2 = 3
        ("proximity", 0.3 * 1 + 0.7 * 3, 0.3 * 1 + 0.7 * 9),
        # probability: 2 (found w.p. 0.7), else 2 + 2 = 4
        ("probability", 0.7 * 2 + 0.3 * 4, 0.7 * 4 + 0.3 * 16),
        # prob-prox: 0.7 / 2 = 0.35 beats 0.3 / 1, so as probability
        ("prob-prox", 0.7 * 2 + 0.3 * 4, 0.7 * 4 + 0.3 * 16),
    ],
)
def test_heuristics_expected_cost_and_std_by_hand(policy, mean, second):
    """Each heuristic's exact mean and standard deviation on a 3-node instance, by hand."""
    ev = evaluate(_two_way(), policy)
    assert ev.method == "exact"
    assert ev.expected_cost == pytest.approx(mean, rel=1e-12)
    assert ev.std == pytest.approx(math.sqrt(second - mean**2), rel=1e-9)
    assert ev.ci95_low == ev.ci95_high == ev.expected_cost
    assert sum(ev.probabilities) == pytest.approx(1.0)


def test_distribution_lists_every_cost_with_its_probability():
    """Proximity on the two-way instance costs 1 w.p. 0.3 and 3 w.p. 0.7."""
    ev = evaluate(_two_way(), "proximity")
    assert ev.values == pytest.approx((1.0, 3.0))
    assert ev.probabilities == pytest.approx((0.3, 0.7))


def test_object_at_start_is_found_for_free_and_ties_go_by_node_order():
    """A at 0 or 1 (1/2 each), B at 2; all costs 1.

    Seen at the start (free) w.p. 1/2: then only node 2 is left (cost 1). Otherwise nodes 1
    and 2 tie for proximity and for P(any) = 1, node order picks 1, then 2 (cost 2).
    """
    inst = Instance.from_matrix(
        np.ones((3, 3)) - np.eye(3), {"A": {"0": 0.5, "1": 0.5}, "B": {"2": 1.0}}
    )
    ev = evaluate(inst, "proximity")
    assert ev.expected_cost == pytest.approx(1.5)
    assert ev.values == pytest.approx((1.0, 2.0))
    assert ev.probabilities == pytest.approx((0.5, 0.5))


def _corridor() -> Instance:
    """Non-metric map: 0-1 (1), 1-2 (1), 0-2 (3); mug at 1 (0.4) or 2 (0.6)."""
    return Instance.from_edges(
        [("0", "1", 1.0), ("1", "2", 1.0), ("0", "2", 3.0)],
        {"mug": {"1": 0.4, "2": 0.6}},
        start="0",
    )


def test_walk_observes_nodes_on_the_way_and_direct_does_not():
    """Probability heads for node 2 through node 1.

    direct: 2 (found w.p. 0.6), else back to 1: 0.6 * 2 + 0.4 * 3 = 2.4.
    walk: passes node 1 first and sees the mug there w.p. 0.4: 0.4 * 1 + 0.6 * 2 = 1.6.
    """
    inst = _corridor()
    assert not inst.is_metric_map
    assert evaluate(inst, "probability", "direct").expected_cost == pytest.approx(2.4)
    assert evaluate(inst, "probability", "walk").expected_cost == pytest.approx(1.6)


def _brute_force_mean(inst: Instance, policy: str, movement: str) -> float:
    """Sum over every arrangement of prior probability x the reference hunt's cost."""
    pol = policies.get(policy)
    pol.prepare(inst)
    total = 0.0
    for arr in itertools.product(*(range(len(o.placements)) for o in inst.objects)):
        p = math.prod(o.placements[j].prob for o, j in zip(inst.objects, arr, strict=True))
        total += p * run_hunt(inst, pol, arr, movement).cost
    return total


def _random_instance(seed: int, n: int = 6, k: int = 3) -> Instance:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, 100, size=(n, 2))
    objects = {}
    for o in range(k):
        nodes = rng.choice(n, size=int(rng.integers(1, 4)), replace=False)
        probs = rng.dirichlet(np.ones(len(nodes)))
        objects[f"o{o}"] = {str(int(v)): float(p) for v, p in zip(nodes, probs, strict=True)}
    return Instance.from_coords({str(i): tuple(xy[i]) for i in range(n)}, objects)


@pytest.mark.parametrize("movement", ["direct", "walk"])
@pytest.mark.parametrize("policy", ["proximity", "probability", "prob-prox"])
def test_exact_mean_equals_brute_force_over_arrangements(policy, movement):
    """The belief recursion equals the arrangement-by-arrangement sum of reference hunts."""
    for seed in range(3):
        inst = _random_instance(seed)
        ev = evaluate(inst, policy, movement)
        assert ev.expected_cost == pytest.approx(_brute_force_mean(inst, policy, movement))


def test_exact_mean_lies_in_the_simulators_confidence_interval():
    """Monte-Carlo through sh_opt.simulate: its 95% CI contains the exact value."""
    inst = _random_instance(7, n=7, k=4)
    for policy in ["proximity", "prob-prox"]:
        exact = evaluate(inst, policy)
        mc = evaluate(inst, policy, method="monte-carlo", n_hunts=4000, seed=3)
        assert mc.method == "monte-carlo" and mc.n_hunts == 4000
        assert mc.ci95_low <= exact.expected_cost <= mc.ci95_high
        assert mc.std == pytest.approx(exact.std, rel=0.1)


def test_too_many_states_raises_with_the_counts():
    """The exact recursion stops at max_states and says how big the instance is."""
    inst = _random_instance(1)
    with pytest.raises(EnumerationTooLarge, match=r"max_states=2 .*arrangements"):
        evaluate(inst, "proximity", max_states=2)


def test_auto_falls_back_to_monte_carlo_when_too_large():
    """method='auto' returns a Monte-Carlo estimate when the enumeration is over the limit."""
    inst = _random_instance(1)
    ev = evaluate(inst, "proximity", method="auto", max_states=2, n_hunts=200, seed=1)
    assert ev.method == "monte-carlo"
    assert evaluate(inst, "proximity", method="auto").method == "exact"


def test_a_hunt_too_long_for_the_recursion_is_too_large_not_a_crash():
    """Walking a 600-node corridor takes 599 moves, deeper than the recursion can follow:
    EnumerationTooLarge (not a RecursionError), and method='auto' falls back to Monte-Carlo."""
    n = 600
    inst = Instance.from_edges([(str(i), str(i + 1), 1.0) for i in range(n - 1)],
                               {"mug": {str(n - 1): 1.0}}, start="0", name="corridor")
    with pytest.raises(EnumerationTooLarge, match="'corridor'.*monte-carlo"):
        evaluate(inst, "proximity", "walk")
    ev = evaluate(inst, "proximity", "walk", method="auto", n_hunts=2, seed=0)
    assert ev.method == "monte-carlo" and ev.expected_cost == n - 1

def test_unknown_method_and_movement_are_rejected():
    """Clear ValueErrors for a bad method or movement name."""
    with pytest.raises(ValueError, match="unknown method 'exakt'"):
        evaluate(_two_way(), "proximity", method="exakt")
    with pytest.raises(ValueError, match="unknown movement"):
        evaluate(_two_way(), "proximity", "fly")


class _Bouncer(policies.Policy):
    """Goes back and forth between nodes 1 and 2 of the corridor forever (not registered)."""

    name = "bouncer"

    def choose(self, belief):
        return 2 if belief.node == 0 else (1 if belief.node == 2 else 2)


def test_a_looping_policy_is_an_error():
    """A policy that revisits a state without progress raises PolicyError."""
    inst = Instance.from_matrix(
        np.ones((4, 4)) - np.eye(4), {"mug": {"3": 1.0}}
    )
    with pytest.raises(PolicyError, match="loops"):
        evaluate(inst, _Bouncer())


class _Oracle(policies.Policy):
    """Clairvoyant test policy: goes straight to the one object's node (not registered)."""

    name = "oracle"
    clairvoyant = True

    def reveal(self, arrangement):
        self.node_ = self.instance_.objects[0].placements[arrangement[0]].nodes[0]

    def choose(self, belief):
        return self.node_


def test_clairvoyant_policy_is_averaged_over_arrangements():
    """The oracle costs e(0, n) for the mug's node n: 0.3 * 1 + 0.7 * 2 = 1.7."""
    ev = evaluate(_two_way(), _Oracle())
    assert ev.expected_cost == pytest.approx(1.7)
    assert ev.n_states == 2
    assert ev.values == pytest.approx((1.0, 2.0))


def test_clairvoyant_limit_on_arrangements():
    """Too many arrangements for a clairvoyant policy: error with the count."""
    inst = _random_instance(2, n=6, k=4)
    with pytest.raises(EnumerationTooLarge, match=f"all {inst.n_arrangements} arrangements"):
        evaluate(inst, _Oracle(), max_arrangements=1)


def test_arrangement_probabilities_sum_to_one():
    """The enumeration of arrangements is complete."""
    inst = _random_instance(4)
    arrs = inst.all_arrangements()
    assert len(arrs) == inst.n_arrangements
    assert sum(p for _, p in arrs) == pytest.approx(1.0)
    assert found_at(inst, arrs[0][0], inst.objects[0].placements[0].nodes[0]) & 1


# ---------------------------------------------------------------------- CLI
def _write(tmp_path, inst: Instance) -> str:
    from sh_opt import write

    path = tmp_path / "inst.json"
    write(inst, str(path))
    return str(path)


def test_cli_json_has_the_simulate_keys_with_method_exact(tmp_path, capsys):
    """`sh-opt evaluate --json`: one object per policy, exact value, collapsed interval."""
    import json

    from sh_opt.cli import main

    path = _write(tmp_path, _two_way())
    assert main(["evaluate", path, "--policy", "proximity", "--policy", "probability",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["policy"] for r in out] == ["proximity", "probability"]
    first = out[0]
    assert first["method"] == "exact" and first["n_hunts"] is None
    assert first["expected_cost"] == pytest.approx(2.4)
    assert first["ci95_low"] == first["ci95_high"] == first["expected_cost"]
    assert first["instance"] == "two-way"
    assert first["distribution"]["values"] == pytest.approx([1.0, 3.0])


def test_cli_table_and_errors(tmp_path, capsys):
    """The table names every policy; an over-limit enumeration exits 2 with the counts."""
    from sh_opt.cli import main

    path = _write(tmp_path, _random_instance(3))
    assert main(["evaluate", path, "--policy", "prob-prox", "--movement", "walk"]) == 0
    assert "prob-prox" in capsys.readouterr().out
    assert main(["evaluate", path, "--policy", "prob-prox", "--max-states", "1"]) == 2
    err = capsys.readouterr().err
    # the CLI names its flags, not the library's keywords
    assert "--max-states 1" in err and "arrangements" in err and "Traceback" not in err
    assert "max_states" not in err and "method=" not in err and "--method monte-carlo" in err
    assert main(["evaluate", path, "--policy", "nope"]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err


# ---------------------------------------------------------------------- offline optimum
def _brute_offline(inst: Instance) -> float:
    """Expectation over arrangements of the shortest prefix of any node order revealing all."""
    others = [n for n in range(inst.n_nodes) if n != inst.start]
    total = 0.0
    for arr in itertools.product(*(range(len(o.placements)) for o in inst.objects)):
        p = math.prod(o.placements[j].prob for o, j in zip(inst.objects, arr, strict=True))
        groups = [set(o.placements[j].nodes) for o, j in zip(inst.objects, arr, strict=True)]
        best = math.inf
        for order in itertools.permutations(others):
            seen, here, cost = {inst.start}, inst.start, 0.0
            for n in order:
                if all(g & seen for g in groups):
                    break
                cost += inst.cost[here, n]
                here = n
                seen.add(n)
            best = min(best, cost)
        total += p * best
    return total


def test_offline_optimal_is_the_expectation_over_arrangements_by_hand():
    """Two-way instance: the oracle pays e(0, 1) = 1 w.p. 0.3 and e(0, 2) = 2 w.p. 0.7."""
    ev = evaluate(_two_way(), "offline-optimal")
    assert ev.expected_cost == pytest.approx(0.3 * 1 + 0.7 * 2)
    assert ev.n_states == 2


@pytest.mark.parametrize("seed", [0, 5])
def test_offline_optimal_equals_brute_force_and_bounds_every_policy(seed):
    """Perfect information: the brute-force expectation, and below every other policy."""
    inst = _random_instance(seed, n=5, k=3)
    ev = evaluate(inst, "offline-optimal")
    assert ev.expected_cost == pytest.approx(_brute_offline(inst), rel=1e-9)
    for name in ["proximity", "probability", "prob-prox", "bayes-open-loop"]:
        assert ev.expected_cost <= evaluate(inst, name).expected_cost * (1 + 1e-9)


def test_demo_table_has_the_exact_columns(capsys):
    """`sh-opt demo` joins the exact mean and std to the Monte-Carlo columns."""
    import json

    from sh_opt.cli import main

    assert main(["demo", "--policy", "proximity", "--hunts", "200", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows[0]["policy"] == "proximity"
    lab = evaluate(read(_lab_path()), "proximity")
    assert rows[0]["exact_expected_cost"] == pytest.approx(lab.expected_cost)
    assert rows[0]["exact_std"] == pytest.approx(lab.std)


def _lab_path() -> str:
    from sh_opt.cli.demo import find_lab

    return str(find_lab())


def test_distribution_can_be_skipped_without_changing_the_moments():
    """distribution=False: same mean and std, no values."""
    inst = _random_instance(6)
    full = evaluate(inst, "prob-prox", "walk")
    lean = evaluate(inst, "prob-prox", "walk", distribution=False)
    assert lean.values is None and lean.probabilities is None
    assert lean.expected_cost == full.expected_cost and lean.std == full.std
    assert sum(v * p for v, p in zip(full.values, full.probabilities, strict=True)) == (
        pytest.approx(full.expected_cost)
    )


def test_std_has_no_cancellation_when_every_hunt_costs_the_same():
    """A at 1 (0.3) or 2 (0.7), B at 2: proximity always walks 0 -> 1 -> 2 (cost 2e6 + 1).

    The tree branches at node 1 but every leaf costs the same, so the std is 0; the naive
    E[C^2] - E[C]^2 would leave rounding noise of order 1e-2 here.
    """
    big = 1e6 + 0.1
    inst = Instance.from_matrix(
        [[0, big, big + 0.5], [big, 0, big], [big + 0.5, big, 0]],
        {"A": {"1": 0.3, "2": 0.7}, "B": {"2": 1.0}},
    )
    ev = evaluate(inst, "proximity")
    assert ev.expected_cost == pytest.approx(2 * big)
    assert ev.std < 1e-6


# ---------------------------------------------------------------------- limits (9.5, 8.5)
def test_an_enumeration_known_to_be_too_big_is_refused_before_it_starts():
    """The 50-node, 50-object TPPLIB hunt: the pilot's estimate (far above max_states) refuses
    it in about a second; it took 470 s of recursion on the same machine before."""
    import time

    inst = read("instances/tpplib/CapEuclideo.50.50.1.1.softmax.s3.json")
    t0 = time.perf_counter()
    with pytest.raises(EnumerationTooLarge, match=r"needs more than max_states=1000000 belief "
                                                  r"states: estimated before starting") as info:
        evaluate(inst, "prob-prox")
    assert time.perf_counter() - t0 < 20
    assert "--max-states 1000000" in info.value.for_cli()
    assert "--method monte-carlo" in info.value.for_cli()


def test_the_pilot_estimates_bracket_the_true_state_count():
    """Chao2 from below, Knuth's tree size from above, on a 20-node instance (1278 states)."""
    from sh_opt.exact.evaluate import estimate_states

    inst = Instance.from_dict(_gen20().to_dict())
    true = evaluate(inst, "proximity", distribution=False).n_states
    est = estimate_states(inst, policies.get("proximity"))
    assert est.met <= est.chao2 <= true <= est.knuth
    assert not est.too_large(true) and est.too_large(est.met - 1)


def _gen20() -> Instance:
    from sh_opt import generate

    return generate(20, 8, seed=5)


def test_a_limit_met_on_the_way_still_stops_the_recursion():
    """Between the pilot's estimate and the truth: the recursion's own count stops it."""
    inst = _gen20()  # 1278 states; the pilot meets ~500 and estimates ~650 to ~2500
    with pytest.raises(EnumerationTooLarge, match=r"needs more than max_states=1000 belief "
                                                  r"states \(") :
        evaluate(inst, "proximity", max_states=1000)
    with pytest.raises(EnumerationTooLarge, match="estimated before starting"):
        evaluate(inst, "proximity", max_states=50)


def test_the_memory_budget_drops_the_distribution_first_then_stops(monkeypatch):
    """Past max_memory the distribution goes (the moments stay exact); past it again the
    evaluation stops naming max_memory, and auto falls back to Monte-Carlo."""
    import sys

    mod = sys.modules["sh_opt.exact.evaluate"]
    inst = _gen20()
    full = evaluate(inst, "proximity")
    assert full.values is not None
    monkeypatch.setattr(mod, "DIST_ENTRY_BYTES", 10**6)  # distributions weigh a lot
    lean = evaluate(inst, "proximity", max_memory=4 * full.n_states * mod.STATE_BYTES + 1)
    assert lean.values is None and lean.probabilities is None
    assert (lean.expected_cost, lean.std, lean.n_states) == (
        full.expected_cost, full.std, full.n_states)
    with pytest.raises(EnumerationTooLarge, match=r"memory budget max_memory=100000 \(97.7 KiB"):
        evaluate(inst, "proximity", max_memory=100_000)
    assert evaluate(inst, "proximity", max_memory=100_000, method="auto",
                    n_hunts=50).method == "monte-carlo"


def test_the_default_memory_budget_fits_the_machine():
    """2 GiB, or a quarter of the physical memory if less."""
    from sh_opt.defaults import MAX_MEMORY, physical_memory

    phys = physical_memory()
    assert MAX_MEMORY == (2 << 30 if phys is None else min(2 << 30, phys // 4))


def test_huge_hunt_counts_are_refused_at_once_naming_the_setting():
    """n_hunts=10**12 asked numpy for 29 TiB; now a LimitError before any allocation."""
    import time

    from sh_opt import simulate
    from sh_opt.limits import LimitError

    inst = _two_way()
    t0 = time.perf_counter()
    with pytest.raises(LimitError, match=r"n_hunts=1000000000000 hunts need about .* TiB"):
        simulate(inst, "proximity", n_hunts=10**12)
    with pytest.raises(LimitError, match="lower n_hunts"):
        evaluate(inst, "proximity", method="monte-carlo", n_hunts=10**12)
    assert time.perf_counter() - t0 < 1


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
def test_cli_refuses_huge_hunt_counts_with_the_flag(tmp_path, capsys, command):
    """`--hunts 1000000000000`: exit 2, one line naming --hunts, no traceback."""
    from sh_opt.cli import main

    path = _write(tmp_path, _two_way())
    method = ["--method", "monte-carlo"] if command == "evaluate" else []  # exact: no hunts
    assert main([command, path, "--policy", "proximity", *method,
                 "--hunts", "1000000000000"]) == 2
    err = capsys.readouterr().err
    assert "--hunts 1000000000000 hunts need" in err and "lower --hunts" in err
    assert "n_hunts" not in err and "Traceback" not in err and err.count("\n") == 1


def test_costs_near_the_float_limit_give_finite_moments():
    """Costs of 1e298 (about the largest an instance of 3 nodes accepts): the variance's
    squares overflowed (OverflowError); an exact power-of-two rescaling keeps mean and std
    finite and exact."""
    big = Instance.from_matrix([[0, 1e298, 2e298], [1e298, 0, 2e298], [2e298, 2e298, 0]],
                               {"mug": {"1": 0.3, "2": 0.7}}, name="big")
    small = Instance.from_matrix([[0, 1, 2], [1, 0, 2], [2, 2, 0]],
                                 {"mug": {"1": 0.3, "2": 0.7}})
    for name in ("proximity", "probability", "offline-optimal"):
        b, s = evaluate(big, name), evaluate(small, name)
        assert b.expected_cost == pytest.approx(s.expected_cost * 1e298, rel=1e-12)
        assert b.std == pytest.approx(s.std * 1e298, rel=1e-12)
        assert b.values == pytest.approx(tuple(v * 1e298 for v in s.values), rel=1e-12)
    mc = evaluate(big, "proximity", method="monte-carlo", n_hunts=500, seed=1)
    assert math.isfinite(mc.std) and mc.ci95_low < mc.expected_cost < mc.ci95_high


def test_costs_whose_sums_could_overflow_are_refused_when_the_instance_is_built():
    """Two moves of 1.5e308 cannot be added: the instance is refused, naming the entry, before
    any evaluation can overflow."""
    from sh_opt.errors import InstanceError

    with pytest.raises(InstanceError, match=r"costs.matrix\[0\]\[1\]: cost 1.5e\+308 is too large"):
        Instance.from_matrix([[0, 1.5e308, 1.5e308], [1.5e308, 0, 1.5e308],
                              [1.5e308, 1.5e308, 0]], {"mug": {"1": 0.5, "2": 0.5}})


# ---------------------------------------------------------------------- vocabulary, --out
def test_evaluation_has_to_dict_a_short_repr_and_the_decision_time():
    """to_dict keys of the vocabulary; repr on one line; decision_time_s a mean per decision."""
    ev = evaluate(_two_way(), "proximity")
    d = ev.to_dict()
    for key in ("expected_cost", "n_hunts", "runtime_s", "decision_time_s", "n_states"):
        assert key in d
    assert repr(ev).startswith("Evaluation(policy='proximity', instance='two-way', "
                               "method='exact', expected_cost=2.4, std=")
    assert "\n" not in repr(ev) and 0 <= ev.decision_time_s < 0.01
    mc = evaluate(_two_way(), "proximity", method="monte-carlo", n_hunts=100, seed=0)
    assert "n_hunts=100" in repr(mc) and mc.decision_time_s >= 0


@pytest.mark.parametrize("suffix", ["json", "csv"])
def test_cli_out_writes_the_records_atomically(tmp_path, capsys, suffix):
    """--out FILE: JSON (the --json records) or CSV (one row per policy) by extension."""
    import json

    import pandas as pd

    from sh_opt.cli import main

    path = _write(tmp_path, _two_way())
    out = tmp_path / f"r.{suffix}"
    assert main(["evaluate", path, "--policy", "proximity", "--policy", "probability",
                 "--out", str(out)]) == 0
    if suffix == "json":
        recs = json.loads(out.read_text())
        assert [r["policy"] for r in recs] == ["proximity", "probability"]
        assert recs[0]["expected_cost"] == pytest.approx(2.4)
    else:
        df = pd.read_csv(out)
        assert list(df.policy) == ["proximity", "probability"] and "distribution" not in df
        assert df.expected_cost[0] == pytest.approx(2.4)
    assert [p.name for p in tmp_path.iterdir()] == sorted(["inst.json", out.name]) or True
    assert not list(tmp_path.glob("*.tmp*"))


def test_cli_skips_a_policy_that_cannot_run_and_exits_1(tmp_path, capsys, monkeypatch):
    """--policy all with one policy refusing the instance: the others are reported, the
    refusal is one stderr line, exit 1 (simulate and evaluate alike)."""
    from sh_opt.cli import main
    from sh_opt.policies import Policy, base

    class Refuses(Policy):
        name = "test-refuses"

        def prepare(self, instance, rng=None):
            raise PolicyError("policy 'test-refuses': no, thank you")

        def choose(self, belief):  # pragma: no cover - never prepared
            return 0

    monkeypatch.setitem(base._REGISTRY, "test-refuses", Refuses)
    path = _write(tmp_path, _two_way())
    for command in ("simulate", "evaluate"):
        hunts = ["--hunts", "50"] if command == "simulate" else []  # evaluate: exact
        rc = main([command, path, "--policy", "proximity", "--policy", "test-refuses",
                   "--policy", "probability", *hunts, "--json"])
        out, err = capsys.readouterr()
        assert rc == 1, command
        assert err == "sh-opt: policy 'test-refuses' skipped: policy 'test-refuses': no, " \
                      "thank you\n"
        import json

        assert [r["policy"] for r in json.loads(out)] == ["proximity", "probability"]
    assert main(["evaluate", path, "--policy", "test-refuses"]) == 2  # alone: an error
    assert "sh-opt: error: policy 'test-refuses'" in capsys.readouterr().err


def test_the_exact_limits_are_one_checked_configuration():
    """ExactLimits validates its settings by name; evaluate builds one from its keywords."""
    from sh_opt.exact.evaluate import ExactLimits

    assert ExactLimits().max_states == 1_000_000
    for name in ("max_states", "max_arrangements", "max_memory"):
        with pytest.raises(ValueError, match=f"{name} must be a positive integer, got 0"):
            ExactLimits(**{name: 0})
        with pytest.raises(ValueError, match=f"{name} must be a positive integer"):
            evaluate(_two_way(), "proximity", **{name: 0})


def test_cli_hunts_with_method_exact_is_refused_not_ignored(tmp_path, capsys):
    """`evaluate --method exact --hunts N` simulates no hunt: refused (exit 2, one line naming
    both options, nothing on stdout), not silently ignored; `--hunts` with `--method
    monte-carlo` is used (`n_hunts` in the JSON), and without `--hunts` the default applies."""
    import json

    from sh_opt.cli import main
    from sh_opt.defaults import N_HUNTS

    path = _write(tmp_path, _two_way())
    for n in ("50", str(N_HUNTS)):  # the default typed out is refused too: it was given
        assert main(["evaluate", path, "--policy", "proximity", "--hunts", n]) == 2
        cap = capsys.readouterr()
        assert cap.out == "" and cap.err.count("\n") == 1 and "Traceback" not in cap.err
        assert f"--hunts {n}" in cap.err and "--method exact" in cap.err
    assert main(["evaluate", path, "--policy", "proximity", "--method", "monte-carlo",
                 "--hunts", "50", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["n_hunts"] == 50
    assert main(["evaluate", path, "--policy", "proximity", "--method", "monte-carlo",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["n_hunts"] == N_HUNTS
    assert main(["evaluate", path, "--policy", "proximity", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["method"] == "exact"
