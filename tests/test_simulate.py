"""The Monte-Carlo simulator, and the ``simulate`` and ``demo`` commands."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from conftest import all_arrangements, paper_rule
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import Instance, PolicyError, run_hunt
from sh_opt.cli import main
from sh_opt.defaults import N_HUNTS
from sh_opt.policies import Policy, get
from sh_opt.simulate import (
    COLUMNS,
    arrangement_from_id,
    arrangement_ids,
    sample_arrangements,
)
from sh_opt.stats import summarize

HEURISTICS = ["proximity", "probability", "prob-prox"]


def reference_costs(inst, name, arrangements, movement):
    pol = get(name)
    pol.prepare(inst)
    recs = [run_hunt(inst, pol, tuple(a), movement) for a in arrangements]
    return np.array([r.cost for r in recs]), np.array([r.visits for r in recs])


# ---------------------------------------------------------------------- the table
def test_rows_and_columns_follow_the_documented_layout(four):
    """One row per hunt and policy, columns in the fixed order, policies in the given order."""
    df = sh_opt.simulate(four, ["prob-prox", "proximity"], n_hunts=50, seed=1)
    assert tuple(df.columns) == COLUMNS
    assert len(df) == 100
    assert df.policy.tolist() == ["prob-prox"] * 50 + ["proximity"] * 50
    assert df.hunt.tolist() == list(range(50)) * 2
    assert set(df.instance) == {"two4"} and set(df.movement) == {"direct"}
    assert (df.decision_time_s >= 0).all()
    assert df.attrs["method"] == "monte-carlo"


@pytest.mark.parametrize("movement", ["direct", "walk"])
@pytest.mark.parametrize(
    "make", [lambda: paper_rule(10, seed=3), lambda: paper_rule(7, n_objects=6, seed=4)],
    ids=["paper-10", "paper-7x6"],
)
def test_costs_equal_the_reference_hunt_loop(make, movement):
    """Every memoised hunt has exactly run_hunt's cost and number of moves."""
    inst = make()
    df = sh_opt.simulate(inst, HEURISTICS, n_hunts=300, seed=7, movement=movement)
    arr = sample_arrangements(inst, 300, 7)
    for name in HEURISTICS:
        rows = df[df.policy == name]
        cost, visits = reference_costs(inst, name, arr, movement)
        np.testing.assert_array_equal(rows.cost.to_numpy(), cost)
        np.testing.assert_array_equal(rows.visits.to_numpy(), visits)


def test_walk_and_direct_differ_on_the_incomplete_map(corr):
    """On the corridor, probability costs 5.4 (direct) and 6.0 (walk) in expectation; the
    stored rows follow each model (the worst walk hunt costs 10, the worst direct one 11)."""
    arrs = [a for a, _ in all_arrangements(corr)]
    direct = sh_opt.simulate(corr, "probability", arrangements=arrs)
    walk = sh_opt.simulate(corr, "probability", arrangements=arrs, movement="walk")
    assert direct.cost.tolist() == [3.0, 7.0, 11.0, 7.0]
    assert walk.cost.tolist() == [2.0, 10.0, 7.0, 5.0]


# ---------------------------------------------------------------------- randomness
def test_same_seed_gives_the_same_rows(lab):
    """Everything but the measured decision times is reproducible."""
    a = sh_opt.simulate(lab, HEURISTICS, n_hunts=200, seed=11)
    b = sh_opt.simulate(lab, HEURISTICS, n_hunts=200, seed=11)
    cols = [c for c in COLUMNS if c != "decision_time_s"]
    pd.testing.assert_frame_equal(a[cols], b[cols])
    c = sh_opt.simulate(lab, HEURISTICS, n_hunts=200, seed=12)
    assert not np.array_equal(a.arrangement.to_numpy(), c.arrangement.to_numpy())


def test_every_policy_meets_the_same_arrangements(lab):
    """Common random numbers: hunt h has the same arrangement for every policy, and the
    arrangements do not depend on which policies are run."""
    df = sh_opt.simulate(lab, HEURISTICS, n_hunts=300, seed=5)
    per = [df[df.policy == p].arrangement.to_numpy() for p in HEURISTICS]
    for other in per[1:]:
        np.testing.assert_array_equal(per[0], other)
    alone = sh_opt.simulate(lab, ["prob-prox"], n_hunts=300, seed=5)
    np.testing.assert_array_equal(alone.arrangement.to_numpy(), per[0])
    np.testing.assert_array_equal(
        alone.cost.to_numpy(), df[df.policy == "prob-prox"].cost.to_numpy()
    )


def test_sampled_arrangements_follow_the_prior(four):
    """Frequencies of the 4 arrangements of two4 (0.1, 0.1, 0.4, 0.4) in 40,000 draws lie
    within 4 standard errors of their probabilities."""
    arr = sample_arrangements(four, 40_000, 2)
    ids = arrangement_ids(four, arr)
    freq = np.bincount(ids, minlength=4) / len(ids)
    # id = cup + 2 * key: (a,b) 0 -> 0.1, (b,b) 1 -> 0.4, (a,c) 2 -> 0.1, (b,c) 3 -> 0.4
    p = np.array([0.1, 0.4, 0.1, 0.4])
    assert np.all(np.abs(freq - p) < 4 * np.sqrt(p * (1 - p) / len(ids)))


def test_arrangement_ids_are_mixed_radix_with_object_zero_least_significant(lab):
    """lab radices (3, 3, 4, 2): (j0, j1, j2, j3) -> j0 + 3 j1 + 9 j2 + 36 j3."""
    arr = np.array([[0, 0, 0, 0], [2, 0, 0, 0], [0, 1, 0, 0], [1, 2, 3, 1]])
    assert arrangement_ids(lab, arr).tolist() == [0, 2, 3, 1 + 6 + 27 + 36]
    assert arrangement_from_id(lab, 70) == (1, 2, 3, 1)
    assert arrangement_from_id(lab, lab.n_arrangements - 1) == (2, 2, 3, 1)
    with pytest.raises(ValueError, match="outside 0..71"):
        arrangement_from_id(lab, 72)


def test_huge_arrangement_spaces_get_exact_python_int_ids():
    """40 objects with 3 placements each: 3**40 > 2**62, ids are exact Python ints."""
    inst = Instance.from_matrix(
        [[0, 1, 1, 1], [1, 0, 1, 1], [1, 1, 0, 1], [1, 1, 1, 0]],
        {f"o{k}": {"a": 0.2, "b": 0.3, "c": 0.5} for k in range(40)},
        nodes=["s", "a", "b", "c"], start="s",
    )
    row = np.full((1, 40), 2)
    ids = arrangement_ids(inst, row)
    assert ids[0] == 3**40 - 1
    assert arrangement_from_id(inst, ids[0]) == (2,) * 40


# ---------------------------------------------------------------------- statistics
def test_mean_lies_in_its_95_percent_interval_around_the_hand_computed_value(box):
    """box4: proximity 4.2, probability 5.8, prob-prox 4.55 (worked out in
    test_heuristics); 5,000 hunts put each inside its 95% Student-t interval."""
    df = sh_opt.simulate(box, HEURISTICS, n_hunts=5000, seed=2024)
    s = summarize(df).set_index("policy")
    for name, exact in [("proximity", 4.2), ("probability", 5.8), ("prob-prox", 4.55)]:
        assert s.loc[name, "ci95_low"] <= exact <= s.loc[name, "ci95_high"]
        assert s.loc[name, "ci95_high"] - s.loc[name, "ci95_low"] < 0.2


def test_interval_covers_the_exact_value_about_95_percent_of_the_time(four):
    """Over 200 independent seeds of 100 hunts, prob-prox's interval on two4 holds 5.6 in
    between 88% and 99% of them (binomial 95%: 92-98%)."""
    arrs = np.array([a for a, _ in all_arrangements(four)])
    cost_of = dict(zip(arrangement_ids(four, arrs).tolist(),
                       reference_costs(four, "prob-prox", arrs, "direct")[0], strict=True))
    hits = 0
    for seed in range(200):
        ids = arrangement_ids(four, sample_arrangements(four, 100, seed))
        lo, hi = _t_interval(np.array([cost_of[i] for i in ids.tolist()]))
        hits += lo <= 5.6 <= hi
    assert 176 <= hits <= 198


def _t_interval(x):
    from sh_opt.stats import mean_ci

    _, _, _, lo, hi = mean_ci(x)
    return lo, hi


# ---------------------------------------------------------------------- arrangements given
def test_stored_arrangements_run_one_hunt_each(lab):
    """Two stored robot runs: one row each per policy, with run_hunt's costs."""
    data = lab.to_dict()
    data["arrangements"] = [
        {"name": "Exp0", "placement": {"plant": "whiteboard", "bear": "whiteboard",
                                        "umbrella": "gc_0", "ball": "kitchen"}},
        {"name": "Exp7", "placement": {"plant": "gc_2", "bear": "whiteboard",
                                        "umbrella": "gc_3", "ball": "kitchen"}},
    ]
    inst = Instance.from_dict(data)
    df = sh_opt.simulate(inst, HEURISTICS, arrangements="stored", movement="walk")
    assert len(df) == 6
    for name in HEURISTICS:
        cost, _ = reference_costs(inst, name, [a.placement for a in inst.arrangements], "walk")
        np.testing.assert_array_equal(df[df.policy == name].cost.to_numpy(), cost)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"policies": "proximity"}, "n_hunts is required"),
        ({"policies": "proximity", "n_hunts": 0}, "positive integer"),
        ({"policies": "proximity", "n_hunts": 5, "seed": -1}, "seed must be a non-negative"),
        ({"policies": [get("proximity"), get("proximity")], "n_hunts": 5}, "given twice"),
        ({"policies": "proximity", "n_hunts": 5, "movement": "fly"}, "unknown movement"),
        ({"policies": "proximity", "arrangements": "stored"}, "no stored arrangements"),
        ({"policies": "proximity", "arrangements": [(0, 2)]}, "placement 2 of object 'key'"),
        ({"policies": "proximity", "arrangements": [(0, 0)], "n_hunts": 3}, "n_hunts=3"),
    ],
)
def test_bad_arguments_are_refused(four, kwargs, message):
    """Each mistake gets a ValueError that says what is wrong."""
    with pytest.raises(ValueError, match=message):
        sh_opt.simulate(four, **kwargs)


def test_unknown_policy_lists_the_known_ones(four):
    """A KeyError naming the registered policies."""
    with pytest.raises(KeyError, match="known policies: proximity"):
        sh_opt.simulate(four, "nope", n_hunts=3)


# ---------------------------------------------------------------------- special policies
class Cheat(Policy):
    """Clairvoyant test policy: goes to the first unfound object's true node."""

    name = "test-cheat"
    clairvoyant = True

    def reveal(self, arrangement):
        self.arrangement_ = arrangement
        self.told_ = getattr(self, "told_", 0) + 1

    def choose(self, belief):
        k = belief.unfound[0]
        return self.instance_.objects[k].placements[self.arrangement_[k]].nodes[0]


class Coin(Policy):
    """Not deterministic: picks any candidate at random, from the generator it is given."""

    name = "test-coin"
    deterministic = False

    def prepare(self, instance, rng=None):
        super().prepare(instance, rng)
        self.rng_ = rng if rng is not None else np.random.default_rng(0)

    def choose(self, belief):
        return int(self.rng_.choice(belief.candidates))


def test_clairvoyant_policies_are_told_each_arrangement_once(lab):
    """The oracle is revealed each distinct arrangement once and matches run_hunt."""
    pol = Cheat()
    df = sh_opt.simulate(lab, pol, n_hunts=400, seed=3)
    assert pol.told_ == df.arrangement.nunique()
    arr = sample_arrangements(lab, 400, 3)
    ref = Cheat()
    ref.prepare(lab)
    np.testing.assert_array_equal(
        df.cost.to_numpy(), [run_hunt(lab, ref, tuple(a)).cost for a in arr]
    )


def test_random_policies_run_through_the_reference_loop(box):
    """A non-deterministic policy is not memoised: its hunts are run_hunt's, in order, with
    the generator policy_rng(seed, name); the same seed gives the same random hunts."""
    from sh_opt.hunt import policy_rng

    df = sh_opt.simulate(box, Coin(), n_hunts=50, seed=1)
    assert df.cost.equals(sh_opt.simulate(box, Coin(), n_hunts=50, seed=1).cost)
    ref = Coin()
    ref.prepare(box, policy_rng(1, "test-coin"))
    arr = sample_arrangements(box, 50, 1)
    np.testing.assert_array_equal(
        df.cost.to_numpy(), [run_hunt(box, ref, tuple(a)).cost for a in arr]
    )


def test_a_looping_policy_is_stopped(tiny_line):
    """The memoised loop refuses a policy that keeps moving without progress."""

    class PingPong(Policy):
        name = "test-ping-pong"

        def choose(self, belief):
            return 1 if belief.node == 0 else 0

    with pytest.raises(PolicyError, match="loops"):
        sh_opt.simulate(tiny_line, PingPong(), arrangements=[(1,)])


# ---------------------------------------------------------------------- command line
def test_cli_json_has_one_object_per_policy(tmp_path, lab_file, capsys):
    """--json: instance, policy, method, n_hunts, expected_cost, ci95_low, ci95_high, ..."""
    out = tmp_path / "rows.csv"
    rc = main(["simulate", str(lab_file), "--policy", "prob-prox", "--policy", "proximity",
               "--hunts", "300", "--seed", "4", "--json", "--out", str(out)])
    assert rc == 0
    recs = json.loads(capsys.readouterr().out)
    assert [r["policy"] for r in recs] == ["prob-prox", "proximity"]
    df = sh_opt.simulate(sh_opt.read(lab_file), ["prob-prox", "proximity"], 300, 4)
    s = summarize(df)
    for r, (_, row) in zip(recs, s.iterrows(), strict=True):
        assert r["instance"] == "lab" and r["method"] == "monte-carlo" and r["n_hunts"] == 300
        assert r["expected_cost"] == pytest.approx(row["mean"])
        assert r["ci95_low"] < r["expected_cost"] < r["ci95_high"]
        assert r["seed"] == 4 and r["movement"] == "direct"
    rows = pd.read_csv(out)
    assert tuple(rows.columns) == COLUMNS and len(rows) == 600


def test_cli_all_runs_every_registered_policy(lab_file, capsys):
    """--policy all: one table row per registered policy, plus the paired comparison."""
    assert main(["simulate", str(lab_file), "--policy", "all", "--hunts", "50"]) == 0
    text = capsys.readouterr().out
    for name in sh_opt.policies.available():
        assert f"\n{name} " in text
    assert "paired differences against the best mean" in text


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--policy", "nope"], "unknown policy 'nope'"),
        (["--movement", "walk", "--arrangements", "stored"], "no stored arrangements"),
    ],
)
def test_cli_errors_are_one_line_and_exit_2(tmp_path, lab_file, capsys, argv, message):
    """Bad input: exit code 2, the message on stderr, no traceback, no output file."""
    out = tmp_path / "rows.csv"
    assert main(["simulate", str(lab_file), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize(
    ("argv", "value"),
    [(["simulate", "x.json", "--hunts", "abc"], "'abc'"),
     (["evaluate", "x.json", "--max-states", "1.5"], "'1.5'")],
)
def test_a_count_that_is_not_a_positive_integer_is_refused_by_name(capsys, argv, value):
    """A count that is not an integer: exit 2 naming the option and the value (argparse said
    'invalid _positive value', after a private function)."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert f"argument {argv[2]}: expected a positive integer, got {value}" in err


def test_demo_prints_every_policy_on_the_lab(lab_file, monkeypatch, capsys):
    """`sh-opt demo` finds instances/paper/lab.json from the current folder."""
    monkeypatch.chdir(lab_file.parents[2])
    assert main(["demo", "--hunts", "200", "--seed", "1"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("lab: 8 nodes, 4 objects, start 'fc'")
    for name in sh_opt.policies.available():
        assert f"\n{name} " in text


def test_demo_json_mean_equals_the_simulator(lab_file, capsys):
    """The demo's Monte-Carlo column is the simulator's mean on the same seed."""
    assert main(["demo", "--instance", str(lab_file), "--hunts", "300", "--seed", "9",
                 "--policy", "prob-prox", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)["rows"][0]
    df = sh_opt.simulate(sh_opt.read(lab_file), "prob-prox", 300, 9)
    assert rec["policy"] == "prob-prox"
    assert rec["mc_expected_cost"] == pytest.approx(df.cost.mean())


def _runs_file(tmp_path, lab):
    """The lab with three stored arrangements ("run0".."run2"), written to runs.json."""
    data = lab.to_dict()
    data["arrangements"] = [
        {"name": f"run{i}", "placement": {"plant": p, "bear": "whiteboard",
                                          "umbrella": u, "ball": "kitchen"}}
        for i, (p, u) in enumerate([("whiteboard", "gc_0"), ("gc_2", "gc_3"), ("gc_3", "gc_1")])
    ]
    path = tmp_path / "runs.json"
    sh_opt.write(Instance.from_dict(data), path)
    return path


def test_cli_stored_arrangements_are_labelled_and_compared_fairly(tmp_path, lab, capsys):
    """--arrangements stored: one hunt per stored run, method "stored-arrangements", no seed;
    the paired comparison is against the best policy that does not see the arrangement."""
    path = _runs_file(tmp_path, lab)
    argv = ["simulate", str(path), "--arrangements", "stored", "--policy", "prob-prox",
            "--policy", "offline-optimal"]
    assert main([*argv, "--json"]) == 0
    recs = json.loads(capsys.readouterr().out)
    assert [r["n_hunts"] for r in recs] == [3, 3]
    assert {r["method"] for r in recs} == {"stored-arrangements"}
    assert {r["seed"] for r in recs} == {None}
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "the given arrangements, one hunt each" in text
    assert "against the best mean (prob-prox)" in text


@pytest.mark.parametrize("hunts", ["50", str(N_HUNTS)])  # the default too: given is given
def test_cli_hunts_with_stored_arrangements_is_refused_not_ignored(tmp_path, lab, capsys, hunts):
    """--hunts N with --arrangements stored (one hunt per stored run) would be ignored: it is
    refused, exit 2, one line naming both options; nothing printed or written."""
    path, out = _runs_file(tmp_path, lab), tmp_path / "rows.csv"
    assert main(["simulate", str(path), "--arrangements", "stored", "--hunts", hunts,
                 "--policy", "prob-prox", "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and not out.exists()
    assert captured.err == (f"sh-opt: error: --hunts {hunts} and --arrangements stored do not go "
                            "together: stored arrangements run one hunt each\n")


def random_map(seed: int, n_nodes: int, n_objects: int) -> Instance:
    """A random connected incomplete map (a random tree plus a few chords, integer lengths)
    with objects at 1-3 nodes, some placements visible from two nodes."""
    rng = np.random.default_rng(seed)
    names = [f"n{i}" for i in range(n_nodes)]
    edges = {}
    for i in range(1, n_nodes):
        edges[(int(rng.integers(i)), i)] = float(rng.integers(1, 10))
    for _ in range(n_nodes // 2):
        a, b = sorted(rng.choice(n_nodes, size=2, replace=False).tolist())
        edges.setdefault((a, b), float(rng.integers(1, 10)))
    objects = {}
    for k in range(n_objects):
        c = int(rng.integers(1, min(3, n_nodes) + 1))
        nodes = rng.choice(n_nodes, size=c, replace=False).tolist()
        p = rng.dirichlet(np.ones(c))
        locs = {}
        for j, n in enumerate(nodes):
            other = int(rng.integers(n_nodes))
            if j == 0 and other not in nodes and rng.random() < 0.3:
                locs[(names[n], names[other])] = float(p[j])
            else:
                locs[names[n]] = float(p[j])
        objects[f"o{k}"] = locs
    return Instance.from_edges(
        [(names[a], names[b], w) for (a, b), w in edges.items()], objects,
        start="n0", nodes=names,
    )


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10**6), n_nodes=st.integers(2, 8), n_objects=st.integers(1, 4),
       movement=st.sampled_from(["direct", "walk"]))
def test_memoised_hunts_equal_run_hunt_on_random_maps(seed, n_nodes, n_objects, movement):
    """Property: on random incomplete maps with multi-node placements, every heuristic's
    simulated hunts have exactly run_hunt's costs and moves."""
    inst = random_map(seed, n_nodes, n_objects)
    df = sh_opt.simulate(inst, HEURISTICS, n_hunts=40, seed=seed, movement=movement)
    arr = sample_arrangements(inst, 40, seed)
    for name in HEURISTICS:
        cost, visits = reference_costs(inst, name, arr, movement)
        rows = df[df.policy == name]
        np.testing.assert_array_equal(rows.cost.to_numpy(), cost)
        np.testing.assert_array_equal(rows.visits.to_numpy(), visits)


def test_a_full_memo_starts_afresh_without_changing_results(monkeypatch, lab):
    """With room for only 3 decisions the memo is cleared over and over; costs are unchanged."""
    import sys

    simulate_module = sys.modules["sh_opt.simulate"]  # the attribute is the function
    ref = sh_opt.simulate(lab, "prob-prox", n_hunts=200, seed=6)
    monkeypatch.setattr(simulate_module, "MEMO_LIMIT", 3)
    small = sh_opt.simulate(lab, "prob-prox", n_hunts=200, seed=6)
    np.testing.assert_array_equal(small.cost.to_numpy(), ref.cost.to_numpy())


def test_all_means_every_registered_policy_in_registry_order(four):
    """simulate(..., "all") runs sh_opt.policies.available(), in that order."""
    df = sh_opt.simulate(four, "all", n_hunts=5, seed=0)
    assert df.policy.unique().tolist() == sh_opt.policies.available()


def test_cli_all_skips_a_policy_that_cannot_run(lab_file, capsys, monkeypatch):
    """`--policy all` with a registered policy that refuses the lab: the others are reported,
    one stderr line names the skipped one, exit 1 (it stopped at the first failure before)."""
    from sh_opt.policies import base

    class Refuses(Policy):
        name = "test-refuses-lab"

        def prepare(self, instance, rng=None):
            raise PolicyError(f"policy 'test-refuses-lab': {instance.n_nodes} nodes, too many")

        def choose(self, belief):  # pragma: no cover - never prepared
            return 0

    monkeypatch.setitem(base._REGISTRY, Refuses.name, Refuses)
    assert main(["simulate", str(lab_file), "--policy", "all", "--hunts", "50"]) == 1
    out, err = capsys.readouterr()
    assert err == ("sh-opt: policy 'test-refuses-lab' skipped: policy 'test-refuses-lab': "
                   "8 nodes, too many\n")
    for name in sh_opt.policies.available():
        assert (f"\n{name} " in out) == (name != Refuses.name)


def test_hunts_and_max_states_defaults_are_one_constant_across_commands(lab_file, capsys):
    """simulate, evaluate and demo share sh_opt.defaults (N_HUNTS, MAX_STATES); simulate and
    evaluate parse an absent --hunts as None (so that a given one can be refused with
    --arrangements stored, or with --method exact) and then run N_HUNTS hunts."""
    from sh_opt.cli import build_parser
    from sh_opt.defaults import MAX_STATES

    parser = build_parser()
    assert parser.parse_args(["demo"]).hunts == N_HUNTS
    for command in ("simulate", "evaluate"):
        assert parser.parse_args([command, "x"]).hunts is None
    assert main(["simulate", str(lab_file), "--policy", "proximity", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["n_hunts"] == N_HUNTS
    assert main(["evaluate", str(lab_file), "--policy", "proximity", "--method",
                 "monte-carlo", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)[0]["n_hunts"] == N_HUNTS
    assert parser.parse_args(["evaluate", "x"]).max_states == MAX_STATES
    assert sh_opt.evaluate.__kwdefaults__["n_hunts"] == N_HUNTS
    assert sh_opt.evaluate.__kwdefaults__["max_states"] == MAX_STATES


def test_limit_errors_name_keywords_in_python_and_flags_on_the_command_line():
    """One mechanism: the error carries the setting names; str() says keywords, for_cli()
    says flags (n_hunts is --hunts)."""
    from sh_opt.limits import LimitError

    e = LimitError("{n_hunts} is too many; lower {n_hunts!} or use {method=monte-carlo} with "
                   "{max_states}", n_hunts=5, max_states=7)
    assert str(e) == ("n_hunts=5 is too many; lower n_hunts or use method='monte-carlo' with "
                      "max_states=7")
    assert e.for_cli() == ("--hunts 5 is too many; lower --hunts or use --method monte-carlo "
                           "with --max-states 7")
