"""table-rollout's close-call rules at the decision itself (issue 10, rollout4): ``far3``
(refine the runner-up only when it is close to the best), ``extra3``/``close3`` (refine more
candidates where their values are close). Checked: the improvement property by exact
evaluation with random settings, determinism with a memo filled by other beliefs, the measured
case that motivated them (the first decision of 8 x 3 seed 11), and the settings' checks. The
agreement with a plain Python lookahead is ``test_table_rollout_speed.py``'s."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_instance
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.policies import get
from sh_opt.policies._rollout_core import BASE_NAMES
from sh_opt.policies._rollout_tables import TableBase

SMALL = 1 << 16


def _kx3(k: int, seed: int) -> sh_opt.Instance:
    return sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                           seed=seed, exclude_start=True, disjoint=True)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(4, 8), n_objects=st.integers(2, 4), seed=st.integers(0, 10**6),
       bases=st.lists(st.sampled_from(BASE_NAMES), min_size=1, max_size=3, unique=True),
       top3=st.integers(1, 3), far3=st.sampled_from([0.0, 0.001, 0.05]),
       extra3=st.integers(0, 3), close3=st.sampled_from([0.0, 0.025, 0.5]),
       w1=st.integers(0, 14), walls=st.booleans())
def test_close_calls_keep_the_improvement_property(n_nodes, n_objects, seed, bases, top3, far3,
                                                   extra3, close3, w1, walls):
    """With any close-call settings (and a work limit that bites) the policy is never worse
    than any of its bases, evaluated exactly."""
    inst = random_instance(n_nodes, n_objects, seed, walls)
    pol = get("table-rollout", bases=bases, top3=top3, table_entries=SMALL, far3=far3,
              extra3=extra3, close3=close3, work_q1=w1, work_cheap=w1)
    cost = sh_opt.evaluate(inst, pol).expected_cost
    for rule in bases:
        base = sh_opt.evaluate(inst, TableBase(rule, table_entries=SMALL)).expected_cost
        assert cost <= base * (1 + 1e-9) + 1e-9


def test_close_calls_only_lower_values_and_stay_a_function_of_the_belief_key():
    """On a 6 x 3 hunt's beliefs: every value with close calls is at most the value without
    (refining only lowers), some are lower, and a policy whose memo holds other beliefs'
    values gives the same arrays."""
    inst = _kx3(6, 3)
    wide = get("table-rollout", far3=0.0, extra3=3, close3=0.5)
    plain = get("table-rollout", far3=0.0, extra3=0)
    used = get("table-rollout", far3=0.0, extra3=3, close3=0.5)
    for p in (wide, plain, used):
        p.prepare(inst)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    for a in b.candidates[:3].tolist():
        for _, m in outcome_distribution(b, a):
            nxt = b.observe_mask(a, m)
            if not nxt.done:
                used.choose(nxt)
    lower = 0
    for belief in [b] + [b.observe_mask(int(a), 0) for a in b.candidates[:2]]:
        c1, q1 = wide.q_values(belief)
        c0, q0 = plain.q_values(belief)
        np.testing.assert_array_equal(c1, c0)
        fin = np.isfinite(q0)
        assert np.all(q1[fin] <= q0[fin] * (1 + 1e-12))
        lower += int(np.sum(q1[fin] < q0[fin] * (1 - 1e-9)))
        c2, q2 = used.q_values(belief)
        np.testing.assert_array_equal(c1, c2)
        np.testing.assert_array_equal(q1, q2)
    assert lower > 0


def test_the_first_decision_of_8x3_seed_11():
    """The case that motivated ``extra3``: at the first decision of kx3 8 x 3 seed 11 the two
    best by the one-step value (node 20 at 8009.1, node 2) refine to 8007 and 8185 while the
    third, node 7 (8201), refines to 7956; without close calls the policy goes to 20, with the
    defaults to 7 (its exact cost then drops from +1.02% to the optimum; measured in
    ``formulations/results/table-rollout-close.log``)."""
    inst = _kx3(8, 11)
    b = Belief.prior(inst)
    pol = get("table-rollout", extra3=0)
    pol.prepare(inst)
    assert pol.choose(b) == 20
    pol.extra3 = 2  # the default; the tables are kept, the memo starts afresh
    pol.prepare(inst)
    assert pol.choose(b) == 7
    cand, q = pol.q_values(b)
    pol.top3, pol.far3, pol.extra3 = 3, 0.0, 0  # node 7 refined by a plain top3 = 3
    pol.prepare(inst)
    c3, q3 = pol.q_values(b)
    i = cand.tolist().index(7)
    assert q[i] == pytest.approx(q3[c3.tolist().index(7)], rel=1e-12)
    assert q[i] < q[cand.tolist().index(20)]


@pytest.mark.parametrize("settings_,field", [({"far3": -0.1}, "far3"), ({"far3": 1.0}, "far3"),
                                             ({"close3": "x"}, "close3"),
                                             ({"extra3": -1}, "extra3"),
                                             ({"extra3": 1.5}, "extra3")])
def test_bad_close_call_settings_are_refused(settings_, field):
    with pytest.raises(ValueError, match=field):
        get("table-rollout", **settings_)
