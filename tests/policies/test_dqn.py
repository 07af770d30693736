"""The DQN policies (``dqn`` = the paper's DQN+Map, ``dqn-nomap`` = its DQN): training budgets
here are tiny (a few hundred steps); the paper-budget numbers are in benchmarks/bench_dqn.py."""

from __future__ import annotations

import doctest
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import test_policy_common as common  # noqa: E402  (the common checks, run here on tiny budgets)
from conftest import box4, line3, paper_rule, two_objects4  # noqa: E402

import sh_opt  # noqa: E402
from sh_opt.errors import PolicyError  # noqa: E402
from sh_opt.policies import base, dqn, get  # noqa: E402
from sh_opt.rl import HuntEnv, observation  # noqa: E402

TINY = {"epochs": 1, "steps_per_epoch": 120, "test_episodes": 8, "batch_size": 16,
        "buffer_size": 200}
SMALL = {"epochs": 4, "steps_per_epoch": 300, "test_episodes": 50}
NAMES = ("dqn", "dqn-nomap")


def test_dqn_is_registered_but_left_out_of_all():
    """Both variants are known by name, but ``all`` (available()) does not train them."""
    assert {"dqn", "dqn-nomap"} <= set(base.available(include_reference=True))
    assert not {"dqn", "dqn-nomap"} & set(base.available())
    assert get("dqn").use_map is True and get("dqn-nomap").use_map is False


def test_paper_defaults():
    """The settings default to the paper's hyper-parameters (Section IV-A)."""
    p = get("dqn").get_params()
    assert p == {
        "use_map": True, "epochs": 40, "steps_per_epoch": 2000, "test_episodes": 200,
        "batch_size": 64, "buffer_size": 20000, "lr": 0.05, "gamma": 0.95, "eps_start": 1.0,
        "eps_decay": 0.1, "eps_final": 0.02, "hidden": (16, 16), "target_update": 100,
        "seed": 0,
    }


def test_importing_sh_opt_does_not_import_torch():
    """torch is imported by training only."""
    code = "import sys, sh_opt; sh_opt.policies.get('dqn'); print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "False"


def test_prepare_without_torch_says_how_to_install(monkeypatch):
    """With torch missing, prepare raises a PolicyError naming the extra to install."""
    monkeypatch.setitem(sys.modules, "torch", None)  # makes `import torch` fail
    with pytest.raises(PolicyError, match=r"pip install 'sh_opt\[dqn\]'"):
        get("dqn", **TINY).prepare(line3())


@pytest.mark.parametrize(("setting", "value"), [("epochs", 0), ("lr", -1.0), ("batch_size", 2.5),
                                                 ("buffer_size", 8), ("hidden", (16, 0))])
def test_bad_setting_is_named(setting, value):
    """An out-of-range setting raises ValueError naming it and the value."""
    with pytest.raises(ValueError, match=setting):
        get("dqn", **{**TINY, "batch_size": 16, setting: value}).prepare(line3())


def test_observation_with_map_is_p_any_and_scaled_costs():
    """DQN+Map input on two_objects4 at the start: (p_any, cost[start] / scale), length 2n."""
    inst = two_objects4()
    env = HuntEnv(inst, use_map=True)
    b = sh_opt.Belief.prior(inst)
    obs = observation(b, True, env.scale)
    assert obs.shape == (2 * inst.n_nodes,)
    np.testing.assert_allclose(obs[: inst.n_nodes], b.p_any, rtol=1e-6)
    np.testing.assert_allclose(obs[inst.n_nodes:], inst.cost[inst.start] / env.scale, rtol=1e-6)
    assert obs[inst.n_nodes + inst.start] == 0.0


def test_observation_without_map_is_distribution_node_and_objects_left():
    """DQN input: per-object probabilities, the current node one-hot, the objects left."""
    inst = two_objects4()
    b = sh_opt.Belief.prior(inst)
    n, k = inst.n_nodes, inst.n_objects
    obs = observation(b, False, 1.0)
    assert obs.shape == (n * k + n + k,)
    np.testing.assert_allclose(obs[: n * k], b.node_prob.ravel(), rtol=1e-6)
    assert obs[n * k + inst.start] == 1.0 and obs[n * k: n * k + n].sum() == 1.0
    np.testing.assert_array_equal(obs[-k:], np.ones(k))


def test_env_rewards_are_minus_scaled_costs_and_the_episode_ends_when_all_are_found():
    """line3 with the mug at b: moving s -> a -> b gives rewards -1/2, -1/2, then terminal."""
    env = HuntEnv(line3())
    assert env.scale == 2.0
    _, info = env.reset(options={"arrangement": (1,)})
    assert not info["done"] and info["mask"].tolist() == [False, True, True]
    _, r1, done1, _, info = env.step(1)
    _, r2, done2, _, _ = env.step(2)
    assert (r1, done1, r2, done2) == (-0.5, False, -0.5, True)
    with pytest.raises(PolicyError):
        env.step(1)


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_gives_the_same_network(name):
    """Two trainings with one seed give identical weights and test curves; another seed not."""
    inst = paper_rule(6, seed=2)
    a, b, c = (get(name, seed=s, epochs=2, steps_per_epoch=200, test_episodes=20)
               for s in (7, 7, 8))
    for pol in (a, b, c):
        pol.prepare(inst)
    for (wa, ba), (wb, bb) in zip(a.result_.layers, b.result_.layers, strict=True):
        np.testing.assert_array_equal(wa, wb)
        np.testing.assert_array_equal(ba, bb)
    assert a.result_.test_costs == b.result_.test_costs
    assert not np.array_equal(a.result_.layers[0][0], c.result_.layers[0][0])


@pytest.mark.parametrize("name", NAMES)
def test_dqn_learns_the_optimal_order_where_prob_prox_does_not(name):
    """box4 (one object: a 0.15 at cost 1, b 0.35 at 2, c 0.5 at 4) by hand: order a, b, c
    costs 1 + 0.85*2 + 0.5*3 = 4.2 (the optimum); prob-prox goes b first (0.35/2 > 0.15/1),
    then c, then a: 2 + 0.65*3 + 0.15*4 = 4.55. The trained policy goes to a first."""
    inst = box4()
    pol = get(name, **SMALL)
    ev = sh_opt.evaluate(inst, pol)
    assert ev.expected_cost == pytest.approx(4.2, rel=1e-12)
    assert pol.choose(sh_opt.Belief.prior(inst).observe_mask(inst.start, 0)) == 1
    assert sh_opt.evaluate(inst, "prob-prox").expected_cost == pytest.approx(4.55, rel=1e-12)


@pytest.mark.parametrize("name", NAMES)
def test_dqn_lies_between_the_optimum_and_the_worst_heuristic(name):
    """Exact expected costs on a paper-rule 5-node instance: optimal <= dqn <= worst heuristic."""
    inst = paper_rule(5, seed=2)  # optimum 812.8, heuristics 814.5 to 972.3
    mine = sh_opt.evaluate(inst, get(name, **SMALL)).expected_cost
    best = sh_opt.solve(inst).expected_cost
    worst = max(sh_opt.evaluate(inst, h).expected_cost
                for h in ("proximity", "probability", "prob-prox"))
    assert best - 1e-9 * best <= mine <= worst + 1e-9 * worst


def test_info_reports_the_training():
    """info() gives the method, the steps, the best epoch and its test cost."""
    pol = get("dqn-nomap", **TINY)
    pol.prepare(line3())
    info = pol.info()
    assert info["method"] == "dqn" and info["steps"] == 120 and info["best_epoch"] == 0
    assert info["best_test_cost"] == min(info["test_costs"]) and info["train_time_s"] > 0


def test_module_example_runs():
    """The example in the module docstring gives its printed value."""
    assert doctest.testmod(dqn, verbose=False).failed == 0


# ---------------------------------------------------------------------- the common checks
@pytest.fixture(params=NAMES)
def tiny_name(request, monkeypatch):
    """Register a tiny-budget twin of ``dqn`` or ``dqn-nomap`` for one test only."""
    parent = type(get(request.param))
    name = f"{request.param}-tiny"
    cls = type("Tiny", (parent,), {"name": name,
                                   "__init__": lambda self, **kw: parent.__init__(
                                       self, **{**TINY, **kw})})
    monkeypatch.setitem(base._REGISTRY, name, cls)
    return name


@pytest.mark.parametrize("instance", list(common.INSTANCES))
def test_common_policy_checks(tiny_name, instance):
    """The checks test_policy_common runs over the policies in ``all``, on every instance
    there: valid moves, every hunt finished, simulate == run_hunt, determinism, >= offline."""
    inst = common.INSTANCES[instance]()
    for movement in common.MOVEMENTS:
        common.test_policy_finishes_every_hunt_through_valid_moves(tiny_name, movement, inst)
        common.test_simulate_gives_the_reference_loop_results(tiny_name, movement, inst)
    common.test_policy_is_deterministic_under_a_seed(tiny_name, inst)
    common.test_no_policy_beats_the_clairvoyant_optimum(tiny_name, inst)
    common.test_policy_reports_its_settings(tiny_name)


def test_prepare_again_on_the_same_instance_keeps_the_network():
    """A second prepare with the same instance and settings keeps the result; a changed
    setting or another instance trains again."""
    inst = line3()
    pol = get("dqn", **TINY)
    pol.prepare(inst)
    first = pol.result_
    pol.prepare(inst)
    assert pol.result_ is first
    pol.seed = 1
    pol.prepare(inst)
    assert pol.result_ is not first
    second = pol.result_
    pol.prepare(box4())
    assert pol.result_ is not second and pol.instance_.name == "box4"
