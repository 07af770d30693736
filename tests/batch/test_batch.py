"""Batch solving: the result schema, the values of solve_many, inputs, failures and the CLI."""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pandas as pd
import pytest
from _batch_frames import TIMING, frame

import sh_opt
from sh_opt import Instance
from sh_opt.batch import COLUMNS, DTYPES, expand_inputs, read_results, run_batch
from sh_opt.batch.schema import check
from sh_opt.cli import main


def near_far() -> Instance:
    """Node 1 is near (cost 1) with probability 0.2, node 2 far (cost 10) with 0.8.

    proximity: 1 + 0.8 * 10 = 9; probability: 10 + 0.2 * 10 = 12;
    offline optimum: 0.2 * 1 + 0.8 * 10 = 8.2.
    """
    return Instance.from_matrix(
        [[0, 1, 10], [1, 0, 10], [10, 10, 0]], {"mug": {"1": 0.2, "2": 0.8}}, name="near-far"
    )


def two_objects() -> Instance:
    """Two objects on four nodes: small, but with outcomes that branch."""
    return Instance.from_matrix(
        [[0, 2, 3, 4], [2, 0, 1, 3], [3, 1, 0, 2], [4, 3, 2, 0]],
        {"a": {"1": 0.5, "3": 0.5}, "b": {"2": 0.6, "3": 0.4}},
        name="two-objects",
    )


def write_suite(folder, n=4, start_seed=0):
    """Paper-rule instances of 4 and 5 nodes as JSON files; returns their paths."""
    paths = []
    for i in range(n):
        inst = sh_opt.generate(4 + i % 2, seed=start_seed + i)
        path = folder / f"g{i}.json"
        sh_opt.write(inst, path)
        paths.append(path)
    return paths


def test_rows_follow_the_schema_in_input_then_policy_order():
    """One row per instance x policy, with exactly the schema's columns and dtypes."""
    df = frame([near_far(), two_objects()], ["probability", "proximity"])
    assert tuple(df.columns) == COLUMNS
    assert {c: str(t) for c, t in df.dtypes.items()} == DTYPES
    check(df)
    assert list(zip(df.instance, df.policy, strict=True)) == [
        ("near-far", "probability"), ("near-far", "proximity"),
        ("two-objects", "probability"), ("two-objects", "proximity"),
    ]
    assert (df.n_nodes.tolist(), df.support_size.tolist()) == ([3, 3, 4, 4], [2, 2, 3, 3])


def test_exact_costs_bounds_and_gaps_match_the_hand_computation():
    """near_far: proximity 9, probability 12, offline optimum 8.2 (see its docstring); the
    Bayes optimum is 9 (two first moves only), which the stand-alone bound certifies, so the
    best lower bound is 9, while the offline bound alone is 8.2."""
    df = frame([near_far()], ["proximity", "probability", "offline-optimal"]).set_index(
        "policy"
    )
    offline = frame([near_far()], ["proximity", "probability"], bound="offline")
    assert offline.lower_bound.tolist() == pytest.approx([8.2] * 2)
    assert (offline.bound_method == "offline").all()
    assert (df.method == "exact").all()
    assert df.expected_cost.to_dict() == pytest.approx(
        {"proximity": 9.0, "probability": 12.0, "offline-optimal": 8.2}
    )
    assert (df.ci95_low == df.expected_cost).all() and (df.ci95_high == df.expected_cost).all()
    assert df.lower_bound.tolist() == pytest.approx([9.0] * 3)
    assert (df.bound_method != "offline").all()
    assert df.loc["proximity", "ratio_to_offline"] == pytest.approx(9 / 8.2)
    assert df.loc["probability", "gap_to_lower_bound"] == pytest.approx(12 / 9 - 1)
    assert df.loc["proximity", "gap_to_lower_bound"] == pytest.approx(0.0, abs=1e-12)
    assert df.loc["offline-optimal", "ratio_to_offline"] == pytest.approx(1.0)
    assert (df.status == "feasible").all() and df.optimum.isna().all()
    assert (df[TIMING] >= 0).all().all()


def test_monte_carlo_interval_covers_the_exact_value():
    """With 4000 hunts, each 95% CI contains the exact expected cost (fixed seed)."""
    inst = two_objects()
    exact = frame([inst], ["proximity", "prob-prox"]).set_index("policy")
    mc = frame([inst], ["proximity", "prob-prox"], method="monte-carlo", hunts=4000,
                    seed=3).set_index("policy")
    assert (mc.method == "monte-carlo").all()
    for p in ("proximity", "prob-prox"):
        assert mc.loc[p, "ci95_low"] < exact.loc[p, "expected_cost"] < mc.loc[p, "ci95_high"]
        assert mc.loc[p, "ci95_high"] - mc.loc[p, "ci95_low"] < 0.2


def test_monte_carlo_policies_meet_the_same_hunts():
    """Common random numbers: the offline optimum on the very same hunts bounds every policy,
    so no Monte-Carlo gap to it is negative; the same seed repeats every number."""
    paths = [sh_opt.generate(6, seed=s) for s in range(3)]
    kw = dict(method="monte-carlo", hunts=200, seed=11)
    a = frame(paths, ["proximity", "probability", "prob-prox"], **kw)
    b = frame(paths, ["prob-prox"], **kw)
    assert (a.gap_to_lower_bound >= -1e-12).all()
    pd.testing.assert_frame_equal(
        a[a.policy == "prob-prox"].drop(columns=TIMING).reset_index(drop=True),
        b.drop(columns=TIMING),
    )
    c = frame(paths, ["prob-prox"], method="monte-carlo", hunts=200, seed=12)
    assert not np.allclose(c.expected_cost, b.expected_cost)


def test_an_instance_gives_the_same_rows_alone_or_among_others(tmp_path):
    """The task's stream depends on the base seed and the instance id, not on the run order."""
    paths = write_suite(tmp_path, 3)
    kw = dict(method="monte-carlo", hunts=100, seed=5)
    together = frame([str(p) for p in paths[::-1]], ["proximity"], **kw)
    alone = frame(str(paths[1]), ["proximity"], **kw)
    row = together[together.instance == paths[1].as_posix()].drop(columns=TIMING)
    pd.testing.assert_frame_equal(row.reset_index(drop=True), alone.drop(columns=TIMING))


def test_inputs_are_files_folders_and_globs(tmp_path):
    """Folders are searched recursively for registered formats (hidden folders left out);
    globs expand; a missing path is an error message; a file reached twice counts once."""
    (tmp_path / "sub").mkdir()
    paths = write_suite(tmp_path / "sub", 2)
    (tmp_path / "sub" / "notes.txt").write_text("not an instance")
    (tmp_path / "sub" / ".ipynb_checkpoints").mkdir()
    (tmp_path / "sub" / ".ipynb_checkpoints" / "g0-checkpoint.json").write_text("{}")
    sources, errors = expand_inputs(
        [tmp_path, str(tmp_path / "sub" / "g*.json"), tmp_path / "nope.json"]
    )
    assert [s for s, _ in sources] == [p.as_posix() for p in paths]
    assert errors == [f"{tmp_path / 'nope.json'}: no such file or folder"]


def test_a_bad_file_in_a_folder_is_reported_and_skipped(tmp_path):
    """The other instances complete; the failure names the file; the rows are the good ones."""
    paths = write_suite(tmp_path, 2)
    (tmp_path / "broken.json").write_text('{"nodes": ["a"], "costs": 3}')
    df = frame(tmp_path, ["proximity"])
    assert sorted(df.instance) == sorted(p.as_posix() for p in paths)
    assert len(df.attrs["failures"]) == 1 and "broken.json" in df.attrs["failures"][0]


def test_cli_exit_code_is_1_when_an_input_fails(tmp_path, capsys):
    """``sh-opt solve`` on a folder with a bad file: rows for the rest, exit code 1."""
    write_suite(tmp_path, 2)
    (tmp_path / "bad.json").write_bytes(b"\xff\xfe not utf-8")
    out = tmp_path / "res.csv"
    code = main(["batch", str(tmp_path), "--policy", "proximity", "--out", str(out),
                 "--no-progress"])
    err = capsys.readouterr().err
    assert code == 1
    assert "bad.json" in err and "UTF-8" in err
    assert len(read_results(out)) == 2


def test_cli_usage_errors_exit_with_2(tmp_path, capsys):
    """An unknown policy, an output file of an unknown type or --jobs 0 is a usage error
    (code 2)."""
    write_suite(tmp_path, 1)
    assert main(["batch", str(tmp_path), "--policy", "nope", "--no-progress"]) == 2
    assert "unknown policy 'nope'" in capsys.readouterr().err
    assert main(["batch", str(tmp_path), "--out", str(tmp_path / "r.xlsx"),
                 "--no-progress"]) == 2
    assert ".parquet or .csv" in capsys.readouterr().err
    out = tmp_path / "r.csv"
    assert main(["batch", str(tmp_path), "--jobs", "0", "--out", str(out), "--no-progress"]) == 2
    assert "jobs must be an integer >= 1, got 0" in capsys.readouterr().err
    assert not out.exists()  # refused before any file is written


def test_cli_output_equals_the_library_frame(tmp_path, capsys):
    """The CLI's parquet file, its --json and solve_many hold the same rows and columns."""
    paths = write_suite(tmp_path, 2)
    out = tmp_path / "r.parquet"
    code = main(["batch", *map(str, paths), "--policy", "proximity", "--policy", "prob-prox",
                 "--out", str(out), "--json", "--no-progress"])
    assert code == 0
    records = json.loads(capsys.readouterr().out)
    lib = frame([str(p) for p in paths], ["proximity", "prob-prox"])
    cli = read_results(out)
    pd.testing.assert_frame_equal(cli.drop(columns=TIMING), lib.drop(columns=TIMING))
    assert [r["expected_cost"] for r in records] == pytest.approx(lib.expected_cost.tolist())
    assert list(records[0]) == list(COLUMNS)


def test_a_policy_failure_gives_a_failed_row_and_is_reported():
    """method='exact' with a tiny state limit cannot evaluate: status 'failed', NaN cost."""
    res = run_batch([two_objects()], ["proximity"], method="exact", max_states=1)
    row = res.frame.iloc[0]
    assert row.status == "failed" and math.isnan(row.expected_cost)
    assert any("max_states=1" in m for m in res.failures)


def test_auto_falls_back_to_monte_carlo_where_exact_does_not_fit():
    """With a state limit too small for the exact recursion, auto simulates instead."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        df = frame([two_objects()], ["proximity"], max_states=1, hunts=500)
    assert df.method.tolist() == ["monte-carlo"]
    assert df.ci95_low[0] < df.expected_cost[0] < df.ci95_high[0]


def test_optimal_fills_the_optimum_bound_and_gaps_of_every_row():
    """near_far has two orders; the optimum is proximity's 9 (< probability's 12), above the
    offline optimum 8.2, so the best bound is 9 and probability's gap is 12 / 9 - 1."""
    df = frame([near_far()], ["optimal", "proximity", "probability", "offline-optimal"])
    df = df.set_index("policy")
    assert df.status.tolist() == ["optimal", "feasible", "feasible", "feasible"]
    assert (df.status == sh_opt.SolveStatus.OPTIMAL).tolist() == [True, False, False, False]
    assert df.optimum.tolist() == pytest.approx([9.0] * 4)
    assert df.bound_method.tolist() == ["solver"] * 4
    assert df.lower_bound.tolist() == pytest.approx([9.0] * 4)
    assert df.loc["optimal", "expected_cost"] == pytest.approx(9.0)
    assert df.loc["optimal", "gap_to_optimum"] == 0 and df.loc["proximity", "gap_to_optimum"] == 0
    assert df.loc["probability", "gap_to_optimum"] == pytest.approx(1 / 3)
    assert df.loc["offline-optimal", "gap_to_optimum"] == pytest.approx(8.2 / 9 - 1)
    assert df.loc["optimal", "runtime_s"] > 0


def test_optimal_value_equals_the_solver_and_bounds_every_policy():
    """On paper-rule instances the optimal row is sh_opt.solve's value, no policy is below it,
    and the offline optimum is below it."""
    insts = [sh_opt.generate(7, seed=s) for s in range(3)]
    df = frame(insts, ["optimal", "bayes-open-loop", "prob-prox", "offline-optimal"])
    for inst in insts:
        rows = df[df.instance == inst.name].set_index("policy")
        value = sh_opt.solve(inst).expected_cost
        assert rows.loc["optimal", "expected_cost"] == pytest.approx(value, rel=1e-9)
        others = rows.drop(index=["optimal", "offline-optimal"])
        assert (others.expected_cost >= value * (1 - 1e-9)).all()
        assert rows.loc["offline-optimal", "expected_cost"] <= value * (1 + 1e-9)


def test_a_solver_stopped_by_its_time_limit_reports_a_certified_bound():
    """18 support nodes with a 10 ms limit: status time-limit on the optimal row, no optimum,
    and the lower bound is at least the offline optimum and at most every policy's cost."""
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, disjoint=True,
                           seed=1)
    df = frame([inst], ["optimal", "prob-prox", "offline-optimal"], time_limit=0.01)
    df = df.set_index("policy")
    assert df.status.to_dict() == {"optimal": "time-limit", "prob-prox": "feasible",
                                   "offline-optimal": "feasible"}
    assert df.optimum.isna().all()
    assert df.lower_bound.iloc[0] >= df.loc["offline-optimal", "expected_cost"] * (1 - 1e-12)
    assert df.loc["prob-prox", "gap_to_lower_bound"] >= 0
    assert df.loc["optimal", "expected_cost"] >= df.lower_bound.iloc[0] * (1 - 1e-9)


def test_cli_progress_bar_with_eta_goes_to_stderr(tmp_path, capsys):
    """Without --no-progress a tqdm bar (count, rate, remaining time) is drawn on stderr and
    stdout holds only the table."""
    write_suite(tmp_path, 2)
    assert main(["batch", str(tmp_path), "--policy", "proximity"]) == 0
    captured = capsys.readouterr()
    assert "2/2" in captured.err and "<" in captured.err  # elapsed<remaining
    assert "bounds=" in captured.err  # the time spent on the bounds, under the bar
    assert "2/2" not in captured.out and "proximity" in captured.out


def test_policy_objects_keep_their_settings_and_a_resume_checks_them(tmp_path):
    """A policy object runs with its own settings (bayes-open-loop limited to 2 candidate
    nodes does not fit 3: skipped, no row, no failure), and a results file made with other
    settings is refused."""
    from sh_opt.policies.bayes import BayesOpenLoop

    out = tmp_path / "r.csv"
    res = run_batch([two_objects()], [BayesOpenLoop(max_nodes=2), "proximity"], out=out)
    assert res.frame.policy.tolist() == ["proximity"] and not res.failures
    assert len(res.skipped) == 1 and "exceed max_nodes=2" in res.skipped[0]
    assert res.skipped[0].count("policy 'bayes-open-loop'") == 1  # the prefix once
    ok = run_batch([two_objects()], [BayesOpenLoop(max_nodes=3)])
    assert ok.frame.status.tolist() == ["feasible"]
    with pytest.raises(ValueError, match="other settings"):
        run_batch([two_objects()], [BayesOpenLoop(max_nodes=3), "proximity"], out=out)


def test_rows_of_a_policy_object_are_not_resumed_by_a_run_with_the_default_policy(tmp_path):
    """A salesman with other settings stored a cost; a run asking for the default salesman
    into the same file is refused instead of reusing that cost as the default's."""
    from sh_opt.policies.base import get

    out = tmp_path / "r.csv"
    inst = sh_opt.generate(12, seed=2)
    custom = run_batch([inst], [get("salesman", exact_max_nodes=2, solution_limit=1)], out=out)
    default = sh_opt.evaluate(inst, "salesman").expected_cost
    assert custom.frame.expected_cost[0] != pytest.approx(default)  # the settings matter
    with pytest.raises(ValueError, match="policies: stored"):
        run_batch([inst], ["salesman"], out=out)


def test_an_error_in_the_offline_bound_is_reported_not_swallowed(monkeypatch):
    """A KeyError while computing the offline optimum is a failure message (the bound is NaN),
    not silently taken for 'no offline policy'."""
    import sh_opt.exact

    real = sh_opt.exact.evaluate

    def broken(instance, policy, *args, **kwargs):
        if policy.clairvoyant:
            raise KeyError("boom")
        return real(instance, policy, *args, **kwargs)

    monkeypatch.setattr(sh_opt.exact, "evaluate", broken)
    res = run_batch([near_far()], ["proximity"], bound="offline")  # the offline bound alone
    assert any("offline optimum" in m and "boom" in m for m in res.failures)
    assert math.isnan(res.frame.lower_bound[0]) and res.frame.expected_cost[0] == 9.0


def test_an_exact_row_can_carry_a_monte_carlo_offline_bound():
    """Ten objects on the same four nodes: 4^10 > 200,000 arrangements, so the offline optimum
    is simulated while proximity's small decision tree is evaluated exactly (schema.py says
    so); the bound is the offline sample mean on the run's 200 hunts, and says so."""
    line = [[abs(i - j) for j in range(5)] for i in range(5)]
    objects = {f"o{k}": {str(n): 0.25 for n in range(1, 5)} for k in range(10)}
    inst = Instance.from_matrix(line, objects, name="crowded")
    df = frame([inst], ["proximity", "offline-optimal"], hunts=200, bound="offline")
    df = df.set_index("policy")
    assert df.method.to_dict() == {"proximity": "exact", "offline-optimal": "monte-carlo"}
    assert df.lower_bound.tolist() == [df.loc["offline-optimal", "expected_cost"]] * 2
    assert df.bound_method.tolist() == ["offline-sampled"] * 2
    assert df.n_hunts.to_dict() == {"proximity": 0, "offline-optimal": 200}


def test_a_solver_stopped_by_its_memory_limit_says_so(monkeypatch):
    """The solver's memory-limit stop is status memory-limit on the optimal row (the other
    row is feasible), with its certified bound and no optimum."""
    import sys

    module = sys.modules["sh_opt.exact.solve"]
    real = module.solve
    monkeypatch.setattr(module, "solve", lambda inst, **kw: real(inst, max_memory_bytes=1, **kw))
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, disjoint=True,
                           seed=1)
    df = frame([inst], ["optimal", "prob-prox"], time_limit=5)
    check(df)
    assert df.status.tolist() == ["memory-limit", "feasible"] and df.optimum.isna().all()
    assert df.bound_method.tolist() == ["solver"] * 2
    assert (df.gap_to_lower_bound >= 0).all()


def test_an_offline_cost_not_proven_optimal_is_not_used_as_a_lower_bound(monkeypatch):
    """If a covering path stopped at its limit (info()['optimal'] False), its cost is no
    lower bound: lower_bound comes from the solver alone and the run reports why."""
    from sh_opt.policies.bounds import OfflineOptimal

    real_info = OfflineOptimal.info
    monkeypatch.setattr(OfflineOptimal, "info", lambda self: {**real_info(self), "optimal": False})
    df = frame([near_far()], ["proximity"], bound="offline")  # the offline bound alone
    assert math.isnan(df.lower_bound.iloc[0])
    assert df.ratio_to_offline.iloc[0] == pytest.approx(9 / 8.2)  # the ratio is still given
    assert any("not proven optimal" in m for m in df.attrs["failures"])
    df = frame([near_far()], ["proximity", "optimal"]).set_index("policy")
    # the bound is then the solver's: the proven optimum, 9 (proximity's cost, see near_far)
    assert df.lower_bound.tolist() == pytest.approx([9.0, 9.0])


def test_an_expensive_policy_too_slow_for_an_instance_is_skipped_with_its_reason():
    """rollout/mcts declare a support size beyond which they take seconds per decision: the
    batch skips them there (a reason naming the way out), computes the rest, exits 0."""
    inst = sh_opt.generate(6, seed=3, name="six")
    small = sh_opt.policies.get("mcts", max_support=2)
    res = sh_opt.run_batch([inst], [small, "proximity"])
    assert res.frame.policy.tolist() == ["proximity"]
    assert any("'mcts' skipped: too slow" in m and "mcts.max_support" in m for m in res.skipped)
    assert not res.failures
