"""The time limit of ``sh_opt.solve`` and ``sh_opt.bound`` holds (issue: "solves that ignore
their time limit"): every phase (tables, incumbent, search, final evaluation) stops by the wall
clock, and what is returned is still certified."""

from __future__ import annotations

import importlib
import time

import numpy as np
import pytest

import sh_opt
from sh_opt.exact import SearchConfig
from sh_opt.exact._deadline import Deadline
from sh_opt.exact._problem import Problem, _kernel, _Table
from sh_opt.exact.solve import _policy_value, _ratio_value
from sh_opt.status import SolveStatus

NO_TABLES = SearchConfig(max_table_entries=0)


def _k10x3():
    """A 10 x 3 hunt (30 support nodes): its optimum needs far more than 600 s."""
    return sh_opt.generate(31, n_objects=10, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)


def _k6x3():
    """A 6 x 3 hunt solved in about 0.3 s with tables, 2.5 s without."""
    return sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)


@pytest.fixture(scope="module", autouse=True)
def _compiled():
    """Compile (or load) every kernel before any timing."""
    sh_opt.solve(sh_opt.generate(6, n_objects=3, seed=0))
    sh_opt.solve(_k6x3(), time_limit=0.05)


@pytest.mark.parametrize("limit", [0.5, 2.0])
def test_a_small_time_limit_is_held_on_a_hunt_that_needs_far_longer(limit):
    """Limit 2 s on 10 x 3 (tables, incumbent evaluation and final evaluation each take
    seconds there): it returns within the limit plus 1 s, status time-limit, with a
    certified bound (positive, below the returned policy's exact value)."""
    inst = _k10x3()
    t = time.perf_counter()
    res = sh_opt.solve(inst, time_limit=limit, max_memory_bytes=2 << 30)
    wall = time.perf_counter() - t
    assert wall <= limit + 1.0, wall
    assert res.status is SolveStatus.TIME_LIMIT
    assert 0 < res.lower_bound < res.expected_cost
    assert res.expected_cost <= res.incumbent
    assert res.runtime_s <= limit + 1.0


def test_a_time_stopped_solve_brackets_the_optimum():
    """Stopped at 0.3 s (without tables the optimum takes about 2.5 s): lower bound <= the
    optimum <= the returned policy's value, and that value is the policy's exact value."""
    inst = _k6x3()
    opt = sh_opt.solve(inst).expected_cost
    t = time.perf_counter()
    res = sh_opt.solve(inst, time_limit=0.3, config=NO_TABLES)
    assert time.perf_counter() - t <= 1.3
    assert res.status is SolveStatus.TIME_LIMIT
    assert res.lower_bound <= opt * (1 + 1e-9) <= res.expected_cost * (1 + 1e-9)
    assert res.lower_bound < opt  # (stopped: not the optimum)
    assert sh_opt.evaluate(inst, res.policy).expected_cost == pytest.approx(
        res.expected_cost, rel=1e-9)


def test_the_bound_holds_its_time_limit_and_stays_below_the_optimum():
    """``sh_opt.bound`` with 1 s on 10 x 3 returns within 2 s, and on 6 x 3 with 0.3 s (no
    tables) its bound is below the optimum."""
    t = time.perf_counter()
    res = sh_opt.bound(_k10x3(), time_limit=1.0)
    assert time.perf_counter() - t <= 2.0
    assert res.status is SolveStatus.TIME_LIMIT and res.lower_bound > 0
    inst = _k6x3()
    opt = sh_opt.solve(inst).expected_cost
    b = sh_opt.bound(inst, time_limit=0.3, config=NO_TABLES)
    assert b.lower_bound <= opt * (1 + 1e-9)


def test_a_stopped_search_kernel_returns_after_one_expansion_with_a_bound():
    """C_STOP set before the call: the kernel expands the root once and returns a certified
    bound (not exact), whatever its expansion budget."""
    K = _kernel()
    inst = _k6x3()
    prob = Problem(inst, config=NO_TABLES)
    memo = _Table()
    memo.ctr[K.C_MAX_EXPAND] = 10**12
    memo.ctr[K.C_STOP] = 1
    value, exact = K.search(prob.local[inst.start], 0, 0, np.inf, 0, True, prob.pb, memo.arrays,
                            prob.sc, memo.ctr)
    assert not exact and memo.ctr[K.C_ABORT] == 1
    assert int(memo.ctr[K.C_EXPANDED]) <= 2 ** inst.n_objects  # the root's outcomes at most
    assert 0 < value <= sh_opt.solve(inst).expected_cost


def test_a_stopped_policy_evaluation_is_discarded_and_the_ratio_policy_is_exact():
    """A passed deadline stops the look-ahead evaluation (``None``, not a partial value);
    the ratio policy is evaluated regardless and its value is its exact expected cost."""
    inst = _k6x3()
    prob = Problem(inst, config=NO_TABLES)
    root = (prob.local[inst.start], 0, 0, True)
    with Deadline(time.perf_counter() - 1.0) as past:
        assert past.passed
        assert _policy_value(prob, _Table(), root, deadline=past) is None
    value, table = _ratio_value(prob, root)
    assert np.isfinite(value) and len(table.actions()) > 0
    from sh_opt.exact.solve import PolicyTable
    from sh_opt.policies.optimal import OptimalPolicy

    policy = OptimalPolicy.from_table(PolicyTable(inst, prob, table.actions()))
    assert sh_opt.evaluate(inst, policy).expected_cost == pytest.approx(value, rel=1e-9)


def test_the_deadline_timer_flags_armed_counters():
    """The timer sets C_STOP on arrays armed before it fires, at once on arrays armed after;
    no deadline (None or inf) never fires."""
    K = _kernel()
    a = np.zeros(K.N_COUNTERS, dtype=np.int64)
    with Deadline(time.perf_counter() + 0.05) as dl:
        dl.arm(a)
        assert a[K.C_STOP] == 0
        time.sleep(0.3)
        assert a[K.C_STOP] == 1 and dl.passed
        b = dl.arm(np.zeros(K.N_COUNTERS, dtype=np.int64))
        assert b[K.C_STOP] == 1
    for never in (None, float("inf")):
        with Deadline(never) as dl:
            c = dl.arm(np.zeros(K.N_COUNTERS, dtype=np.int64))
            assert dl.at is None and not dl.passed and dl.left() == np.inf
            assert c[K.C_STOP] == 0


def test_the_improved_policy_is_evaluated_exactly_and_never_below_the_optimum():
    """After a search stopped by its state budget, the hybrid improved at its first
    decisions (levels 0 and 1, widths 2 and 30) has the value that ``evaluate`` gives its
    table, and that value is at least the optimum."""
    from sh_opt.exact.solve import PolicyTable, _search
    from sh_opt.policies.optimal import OptimalPolicy

    inst = _k6x3()
    opt = sh_opt.solve(inst).expected_cost
    prob = Problem(inst, config=NO_TABLES)
    root = (prob.local[inst.start], 0, 0, True)
    captured = {}
    S = importlib.import_module("sh_opt.exact.solve")

    real_run = S._run

    def run(p, r, memo, *a, **k):
        captured["memo"] = memo
        return real_run(p, r, memo, *a, **k)

    S._run = run
    try:
        out = _search(prob, root, None, 3000, time.perf_counter())
    finally:
        S._run = real_run
    assert out["status"] is SolveStatus.STATE_LIMIT
    memo = captured["memo"]
    for level, width in ((0, 2), (1, 2), (1, 30)):
        got = S._improved_value(prob, memo, root, level, width=width, bounds=_Table())
        assert got is not None
        value, table = got
        policy = OptimalPolicy.from_table(PolicyTable(inst, prob, table.actions()))
        assert sh_opt.evaluate(inst, policy).expected_cost == pytest.approx(value, rel=1e-9)
        assert value >= opt * (1 - 1e-9)
