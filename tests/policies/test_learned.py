"""The ``learned`` policy: shipped weights, features, NumPy/PyTorch twins, training, quality.

The suite never retrains the shipped weights; one test trains a few steps on two tiny
instances to check that the training code runs and that its loss falls.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import all_arrangements, box4, corridor, expected_by_enumeration, make_lab, paper_rule

import sh_opt
from sh_opt.belief import Belief
from sh_opt.errors import PolicyError
from sh_opt.policies import available, get
from sh_opt.policies.learned import N_FEATURES, LearnedPolicy, features, load_weights, scores


@pytest.fixture(scope="module")
def weights():
    return load_weights()


def test_registered_shipped_and_numpy_only(weights):
    assert "learned" in available(include_reference=True)
    pol = get("learned")
    assert pol.deterministic and not pol.clairvoyant
    assert weights["mean"].shape == (N_FEATURES,)
    assert int(weights["n_layers"]) >= 1


def test_features_by_hand():
    """Path 0 - 1 - 2 (unit edges), one mug at node 1 or 2 (1/2 each), robot at node 0."""
    inst = sh_opt.Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]],
                                       {"mug": {"1": 0.5, "2": 0.5}})
    b = Belief.prior(inst).observe_mask(0, 0)
    cand, x, dist = features(b)
    np.testing.assert_array_equal(cand, [1, 2])
    scale = 1.5  # mean cost from node 0 to the candidates
    np.testing.assert_allclose(x[:, 0], [0.5, 0.5])  # p_any
    np.testing.assert_allclose(x[:, 3], [1 / scale, 2 / scale])  # scaled cost
    np.testing.assert_allclose(dist, [[0, 1 / scale], [1 / scale, 0]])
    r = 0.5 / (np.array([1, 2]) / scale + 0.05)
    np.testing.assert_allclose(x[:, 4], r / r.max())
    np.testing.assert_allclose(x[:, 6], [1 / scale, 1 / scale])  # nearest other candidate
    np.testing.assert_allclose(x[:, 7], [0, 1])  # cost rank
    np.testing.assert_allclose(x[:, 10], [0.5, 0.5])  # 1 / #candidates
    # after a miss at node 1 the mug is certainly at node 2
    b2 = b.observe_mask(1, 0)
    cand2, x2, _ = features(b2)
    np.testing.assert_array_equal(cand2, [2])
    assert x2[0, 9] == 1  # one object certain to be there


def test_scores_are_permutation_equivariant(weights):
    inst = sh_opt.generate(15, seed=7)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    _, x, dist = features(b)
    perm = np.random.default_rng(0).permutation(len(x))
    s = scores(weights, x, dist)
    s_perm = scores(weights, x[perm], dist[np.ix_(perm, perm)])
    np.testing.assert_allclose(s_perm, s[perm], rtol=1e-12, atol=1e-12)


def test_torch_forward_is_the_numpy_forward(weights):
    torch = pytest.importorskip("torch")
    from sh_opt.rl.imitation import Sample, _batches, _forward

    samples = []
    for seed in (1, 2):
        inst = sh_opt.generate(10 + 5 * seed, seed=seed)
        b = Belief.prior(inst).observe_mask(inst.start, 0)
        _, x, dist = features(b)
        samples.append(Sample(x, dist, 0, 1.0))
    x, dist, mask, _, _ = _batches(samples)
    p = {k: torch.tensor(v) for k, v in weights.items()}
    out = _forward(torch, p, p["mean"], p["std"], int(weights["n_layers"]),
                   torch.tensor(x), torch.tensor(dist), torch.tensor(mask)).numpy()
    for j, s in enumerate(samples):
        k = len(s.x)
        np.testing.assert_allclose(out[j, :k], scores(weights, s.x, s.dist), rtol=1e-9,
                                   atol=1e-9)
        assert (out[j, k:] < -1e29).all()


def test_decision_depends_on_the_belief_key_only():
    inst = sh_opt.generate(12, seed=3)
    pol = get("learned")
    pol.prepare(inst)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    again = Belief.prior(inst).observe_mask(inst.start, 0)
    assert pol.choose(b) == pol.choose(again)
    assert pol.choose(b) in set(b.candidates.tolist())


def test_refuses_a_belief_of_another_instance():
    pol = get("learned")
    pol.prepare(sh_opt.generate(8, seed=1))
    other = sh_opt.generate(8, seed=2)
    with pytest.raises(PolicyError, match="not prepared"):
        pol.choose(Belief.prior(other))


def test_bad_weights_file_is_named(tmp_path):
    bad = tmp_path / "w.npz"
    np.savez(bad, mean=np.zeros(3))
    with pytest.raises(PolicyError, match="w.npz"):
        LearnedPolicy(str(bad)).prepare(sh_opt.generate(8, seed=1))
    with pytest.raises(PolicyError, match="not found"):
        LearnedPolicy(str(tmp_path / "missing.npz")).prepare(sh_opt.generate(8, seed=1))


def test_shipped_policy_is_close_to_the_optimum_on_unseen_instances():
    """Measured quality (benchmarks/bench_learned.py has the full table): on unseen paper-rule
    instances of 10 nodes the mean ratio to the Bayes optimum stays below 1.05 (measured with
    the shipped weights: 1.0025, worst 1.015) and the policy is better on average than
    prob-prox (1.029)."""
    ratios, pp = [], []
    for seed in range(900, 906):
        inst = sh_opt.generate(10, seed=seed)
        opt = sh_opt.solve(inst).expected_cost
        ratios.append(sh_opt.evaluate(inst, "learned").expected_cost / opt)
        pp.append(sh_opt.evaluate(inst, "prob-prox").expected_cost / opt)
    assert min(ratios) >= 1 - 1e-9  # nothing beats the optimum (a check of both codes)
    assert np.mean(ratios) < 1.05
    assert np.mean(ratios) < np.mean(pp)


def test_training_runs_and_its_loss_falls(tmp_path):
    pytest.importorskip("torch")
    from sh_opt.rl.imitation import save_weights, train

    insts = [sh_opt.generate(6, seed=1), sh_opt.generate(7, seed=2)]
    w, losses = train(insts, rounds=1, epochs=15, hidden=8, n_layers=1, lr=1e-2, seed=0)
    assert losses[14] < losses[0]
    out = tmp_path / "w.npz"
    save_weights(out, w, command="test")
    pol = LearnedPolicy(str(out))
    cost = sh_opt.evaluate(insts[0], pol).expected_cost
    assert cost >= sh_opt.solve(insts[0]).expected_cost * (1 - 1e-9)


@pytest.mark.parametrize("movement", ["direct", "walk"])
@pytest.mark.parametrize("make", [make_lab, corridor, box4, lambda: paper_rule(12, seed=4)])
def test_exact_evaluation_equals_the_enumerated_hunts(make, movement):
    """The common policy checks, run here too (they cover ``available()``, which leaves a
    ``reference`` policy out): exact evaluation = enumeration of run_hunt over every
    arrangement, under both movement models, and the simulator agrees hunt by hunt."""
    inst = make()
    pol = get("learned")
    ev = sh_opt.evaluate(inst, pol, movement).expected_cost
    assert ev == pytest.approx(expected_by_enumeration(inst, pol, movement), rel=1e-9)
    arrs = [a for a, _ in all_arrangements(inst)][:40]
    df = sh_opt.simulate(inst, "learned", arrangements=arrs, movement=movement)
    pol.prepare(inst)
    ref = [sh_opt.run_hunt(inst, pol, a, movement).cost for a in arrs]
    np.testing.assert_allclose(df.cost.to_numpy(), ref, rtol=1e-12)
