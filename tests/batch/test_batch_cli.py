"""The verbs (`sh-opt solve` one instance, `sh-opt batch` many, the deprecated spellings),
the configuration, the status vocabulary in results files, bounds within the time limit, and
summaries over comparable instances (issue 9)."""

from __future__ import annotations

import json
import math
import time
import warnings
from types import SimpleNamespace

import pandas as pd
import pytest

import sh_opt
from sh_opt import Instance
from sh_opt.batch import BatchConfig, read_results, run_batch, solve_many
from sh_opt.cli import COMMANDS, main
from sh_opt.status import SolveStatus


def near_far() -> Instance:
    """proximity 9, probability 12, offline optimum 8.2, optimum 9 (see test_batch)."""
    return Instance.from_matrix(
        [[0, 1, 10], [1, 0, 10], [10, 10, 0]], {"mug": {"1": 0.2, "2": 0.8}}, name="near-far"
    )


def crowded() -> Instance:
    """Ten objects on four nodes: 4^10 arrangements, so the offline bound is sampled."""
    line = [[abs(i - j) for j in range(5)] for i in range(5)]
    objects = {f"o{k}": {str(n): 0.25 for n in range(1, 5)} for k in range(10)}
    return Instance.from_matrix(line, objects, name="crowded")


# ---------------------------------------------------------------------- library
def test_run_batch_is_public_and_takes_one_config_or_overrides():
    """sh_opt.run_batch and sh_opt.BatchConfig; keyword overrides replace config fields; an
    unknown keyword is a TypeError naming the settings; hunts= is the old n_hunts=."""
    assert sh_opt.run_batch is run_batch and sh_opt.BatchConfig is BatchConfig
    cfg = BatchConfig(method="monte-carlo", n_hunts=50)
    a = run_batch([near_far()], ["proximity"], cfg).frame
    b = run_batch([near_far()], ["proximity"], method="monte-carlo", n_hunts=50).frame
    c = run_batch([near_far()], ["proximity"], cfg, hunts=50).frame
    drop = ["decision_time_s", "runtime_s", "bound_time_s"]
    pd.testing.assert_frame_equal(a.drop(columns=drop), b.drop(columns=drop))
    pd.testing.assert_frame_equal(a.drop(columns=drop), c.drop(columns=drop))
    assert a.n_hunts.tolist() == [50]
    with pytest.raises(TypeError, match="unknown batch setting.*'hunt'.*n_hunts"):
        run_batch([near_far()], ["proximity"], hunt=3)


def test_solve_many_is_a_deprecated_alias_with_the_same_frame():
    """solve_many warns (DeprecationWarning) and returns run_batch's frame."""
    with pytest.warns(DeprecationWarning, match="run_batch"):
        old = solve_many([near_far()], ["proximity"])
    new = run_batch([near_far()], ["proximity"]).frame
    drop = ["decision_time_s", "runtime_s", "bound_time_s"]
    pd.testing.assert_frame_equal(old.drop(columns=drop), new.drop(columns=drop))


@pytest.mark.parametrize("suffix", [".parquet", ".csv"])
def test_status_compares_with_the_enum_on_a_frame_read_back(tmp_path, suffix):
    """`df.status == sh_opt.SolveStatus.TIME_LIMIT` on a results file read back: the optimal
    row stopped at its limit is time-limit, the other rows are feasible."""
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, disjoint=True,
                           seed=1)
    out = tmp_path / f"r{suffix}"
    run_batch([inst], ["optimal", "prob-prox"], time_limit=0.05, out=out)
    df = read_results(out)
    assert (df.status == sh_opt.SolveStatus.TIME_LIMIT).tolist() == [True, False]
    assert (df.status == SolveStatus.TIME_LIMIT).tolist() == [True, False]
    assert (df.status == SolveStatus.FEASIBLE).tolist() == [False, True]
    # which bound is tightest within 0.05 s depends on the machine's load (a loaded run got the
    # sampled offline bound): any of the schema's bound methods, never an unnamed one
    from sh_opt.batch.schema import BOUND_METHODS

    assert df.bound_method.tolist()[0] in BOUND_METHODS
    assert df.bound_method.notna().all() and (df.bound_time_s >= 0).all()


# ---------------------------------------------------------------------- bounds and time
def test_the_time_limit_bounds_the_offline_bound():
    """200,000 sampled hunts of the offline bound would take minutes; with time_limit=1 it
    stops after about a second (plus the drawing of the arrangement sample) with the mean of
    the hunts done, reported, bound_method offline-sampled (the policy row itself is exact and
    not cut)."""
    t0 = time.perf_counter()
    res = run_batch([crowded()], ["proximity"], n_hunts=200_000, time_limit=1.0,
                    bound="offline")
    wall = time.perf_counter() - t0
    row = res.frame.iloc[0]
    assert row.bound_method == "offline-sampled" and row.method == "exact"
    assert row.bound_time_s < 1.0 + 2.0  # the sample's drawing and one short chunk more
    assert wall < 60
    assert any("time limit reached after" in m and "of 200000 hunts" in m
               for m in res.notes)
    assert not res.failures  # a bound cut short is no failure
    assert 0 < row.lower_bound < row.expected_cost * 1.5


def test_the_time_limit_is_shared_by_the_bounds_and_the_solver():
    """With optimal in the run the bounds get half of the limit and the solver the rest: the
    bound took at most about half (the solver stops at the limit or proves the optimum)."""
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, disjoint=True,
                           seed=1)
    res = run_batch([inst], ["optimal"], time_limit=2.0, bound="offline")
    row = res.frame.iloc[0]
    assert row.status in ("time-limit", "optimal")
    assert row.bound_time_s < 1.0 + 1.5


def test_no_bound_computes_none(capsys, tmp_path):
    """--no-bound (= --bound none): no offline bound, no ratio, no bound time; --bound with
    --no-bound contradicting it is a usage error."""
    path = tmp_path / "nf.json"
    sh_opt.write(near_far(), path)
    assert main(["batch", str(path), "--policy", "proximity", "--no-bound", "--json",
                 "--no-progress"]) == 0
    rec = json.loads(capsys.readouterr().out)[0]
    assert rec["lower_bound"] is None and rec["bound_method"] is None
    assert rec["ratio_to_offline"] is None and rec["bound_time_s"] is None
    assert rec["expected_cost"] == pytest.approx(9.0)
    assert main(["batch", str(path), "--no-bound", "--bound", "offline", "--no-progress"]) == 2


def test_a_tighter_stand_alone_bound_is_used_and_named(monkeypatch):
    """The hook: where sh_opt.exact.bound gives a larger bound than the offline one, it is the
    row's lower_bound and bound_method is its method; a smaller one is not used; with
    bound='offline' it is not called."""
    import sh_opt.exact

    calls = []

    def fake(instance, time_limit=None, movement="direct"):
        calls.append(time_limit)
        return SimpleNamespace(lower_bound=8.5 if instance.name == "near-far" else 0.1,
                               method="fake-relaxation", status="optimal")

    monkeypatch.setattr(sh_opt.exact, "bound", fake, raising=False)
    row = run_batch([near_far()], ["proximity"], isolation="none").frame.iloc[0]
    assert (row.lower_bound, row.bound_method) == (8.5, "fake-relaxation")
    assert row.gap_to_lower_bound == pytest.approx(9 / 8.5 - 1)
    assert row.ratio_to_offline == pytest.approx(9 / 8.2)  # the ratio stays the offline one
    other = near_far().replace(name="other")
    row = run_batch([other], ["proximity"], isolation="none").frame.iloc[0]
    assert (row.lower_bound, row.bound_method) == (pytest.approx(8.2), "offline")
    n = len(calls)
    run_batch([near_far()], ["proximity"], bound="offline", isolation="none")
    assert len(calls) == n


# ---------------------------------------------------------------------- summaries
def test_the_summary_compares_policies_over_common_instances_only():
    """Three instances, q skipped on one: the means are over the two where both have rows,
    and the header says how many were left out."""
    from sh_opt.batch import common_instances
    from sh_opt.cli.batch import _table

    rows = []
    for i in range(31):
        for pol, cost in (("p", 10.0), ("q", 20.0 if i else math.nan)):
            if pol == "q" and i == 0:
                continue  # skipped
            rows.append({"instance": f"i{i}", "instance_hash": f"h{i}", "policy": pol,
                         "expected_cost": cost + i, "ratio_to_offline": 1.0,
                         "gap_to_lower_bound": 0.0, "status": "feasible", "method": "exact",
                         "ci95_low": cost, "ci95_high": cost, "lower_bound": 1.0})
    df = pd.DataFrame(rows)
    common = common_instances(df)
    assert common.attrs == {"n_instances": 30, "n_left_out": 1}
    text = _table(df)
    assert "means over the 30 of 31 instances" in text and "1 left out" in text
    p_mean = sum(10.0 + i for i in range(1, 31)) / 30
    assert f"{p_mean:.4g}" in text


# ---------------------------------------------------------------------- skipped policies
def test_a_policy_that_does_not_fit_is_skipped_not_failed(tmp_path, capsys):
    """--policy-param bayes-open-loop.max_nodes=2 on a 4-node instance: skipped (exit 0),
    named once with the flag to raise it; a malformed --policy-param is a usage error."""
    path = tmp_path / "g.json"
    sh_opt.write(sh_opt.generate(5, seed=1), path)
    code = main(["batch", str(path), "--policy", "bayes-open-loop", "--policy", "proximity",
                 "--policy-param", "bayes-open-loop.max_nodes=2", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0
    assert "skipped" in err and "--policy-param bayes-open-loop.max_nodes=N" in err
    assert err.count("policy 'bayes-open-loop'") == 1
    with pytest.raises(SystemExit) as exc:
        main(["batch", str(path), "--policy-param", "max_nodes=2", "--no-progress"])
    assert exc.value.code == 2 and "NAME.KEY=VALUE" in capsys.readouterr().err
    assert main(["batch", str(path), "--policy", "proximity", "--policy-param",
                 "salesman.exact_max_nodes=2", "--no-progress"]) == 2


# ---------------------------------------------------------------------- verbs
def test_batch_is_a_command_and_solve_is_one_instance(tmp_path, capsys):
    """`sh-opt solve FILE --json` prints the solver's record; --out writes the same JSON
    atomically; two files give an array."""
    assert "batch" in COMMANDS and "solve" in COMMANDS
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    sh_opt.write(near_far(), a)
    sh_opt.write(sh_opt.generate(5, seed=1, name="g"), b)
    out = tmp_path / "res.json"
    assert main(["solve", str(a), "--json", "--out", str(out)]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["status"] == "optimal" and rec["expected_cost"] == pytest.approx(9.0)
    assert json.loads(out.read_text()) == rec
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    assert main(["solve", str(a), str(b), "--json"]) == 0
    recs = json.loads(capsys.readouterr().out)
    assert [r["instance"] for r in recs] == ["near-far", "g"]


def test_optimize_is_a_deprecated_alias_of_solve(tmp_path, capsys):
    """`sh-opt optimize FILE` warns on stderr and prints what `solve` prints."""
    a = tmp_path / "a.json"
    sh_opt.write(near_far(), a)
    assert main(["solve", str(a), "--json"]) == 0
    new = json.loads(capsys.readouterr().out)
    assert main(["optimize", str(a), "--json"]) == 0
    captured = capsys.readouterr()
    old = json.loads(captured.out)
    assert "deprecated" in captured.err and "sh-opt solve" in captured.err
    assert {k: v for k, v in old.items() if k != "runtime_s"} == {
        k: v for k, v in new.items() if k != "runtime_s"}


@pytest.mark.parametrize("extra", [["--policy", "proximity"], ["--jobs", "1"],
                                   ["--method", "exact"], ["--hunts", "100"],
                                   ["--out", "r.parquet"], ["--executor", "local"]])
def test_solve_with_batch_options_runs_the_batch_with_a_warning(tmp_path, capsys, monkeypatch,
                                                                extra):
    """The old batch spelling `sh-opt solve DIR --policy ...` still runs the batch (one
    release) and says to use `sh-opt batch`."""
    monkeypatch.chdir(tmp_path)
    sh_opt.write(near_far(), tmp_path / "a.json")
    args = ["solve", "a.json", *extra, "--no-progress"]
    if "--policy" not in extra:
        args += ["--policy", "proximity"] if extra[0] != "--out" else []
    assert main(args) == 0
    captured = capsys.readouterr()
    assert "deprecated" in captured.err and "sh-opt batch" in captured.err
    assert "proximity" in captured.out or "policy" in captured.out


def test_solve_given_a_folder_runs_the_batch(tmp_path, capsys):
    """A folder is a batch input: deprecated spelling, same rows as `sh-opt batch`."""
    sh_opt.write(near_far(), tmp_path / "a.json")
    assert main(["solve", str(tmp_path), "--policy", "proximity", "--json",
                 "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "deprecated" in captured.err
    assert json.loads(captured.out)[0]["expected_cost"] == pytest.approx(9.0)


def test_warnings_from_a_clean_batch_are_none():
    """A run with nothing wrong issues no warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = run_batch([near_far()], ["proximity", "optimal"])
    assert not res.failures and not res.skipped


@pytest.mark.parametrize("paths", [["nope.json"], ["nope/", "missing-*.json"]])
def test_batch_with_no_instance_file_is_a_usage_error_and_writes_nothing(
        paths, tmp_path, monkeypatch, capsys):
    """Every argument a typo (no such file, no glob match): exit 2 with one line naming them,
    and no results file or journal (it used to exit 1 and leave an empty results file)."""
    monkeypatch.chdir(tmp_path)
    assert main(["batch", *paths, "--policy", "prob-prox", "--out", "r.csv",
                 "--no-progress"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    for p in paths:
        assert p in err
    assert list(tmp_path.iterdir()) == []


def test_batch_with_one_missing_input_among_good_ones_still_exits_1(tmp_path, capsys):
    """A missing path beside a good file: the good one is computed, the missing one reported
    (exit 1, as documented), so only the every-input-missing case changed."""
    good = tmp_path / "nf.json"
    sh_opt.write(near_far(), good)
    out = tmp_path / "r.csv"
    assert main(["batch", str(good), str(tmp_path / "nope.json"), "--policy", "prob-prox",
                 "--out", str(out), "--no-progress", "--no-bound"]) == 1
    assert "nope.json: no such file or folder" in capsys.readouterr().err
    assert len(pd.read_csv(out)) == 1


@pytest.mark.parametrize(("flag", "value", "keyword", "cli", "library"), [
    ("--hunts", "0", "n_hunts", "--hunts must be an integer >= 2, got 0",
     "n_hunts must be an integer >= 2, got 0"),
    ("--hunts", "20000000", "n_hunts", "--hunts 20000000 is more than the 10,000,000 accepted",
     "n_hunts=20000000 is more than the 10,000,000 accepted"),
    ("--max-states", "0", "max_states", "--max-states must be an integer >= 1, got 0",
     "max_states must be an integer >= 1, got 0"),
    ("--seed", "-1", "seed", "--seed must be an integer >= 0, got -1",
     "seed must be an integer >= 0, got -1"),
])
def test_a_setting_out_of_range_names_the_flag_on_the_command_line(
        flag, value, keyword, cli, library, tmp_path, capsys):
    """The command line names its flag (`--hunts`), the library its keyword (`n_hunts`); it
    used to say `n_hunts` on the command line too. Exit 2, one line, nothing written."""
    out = tmp_path / "r.csv"
    assert main(["batch", str(tmp_path), flag, value, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"sh-opt: error: {cli}") and len(err.splitlines()) == 1
    assert not out.exists()
    with pytest.raises(ValueError, match=library.replace(".", r"\.")):
        BatchConfig(**{keyword: int(value)})


def test_the_skip_hint_names_the_policy_that_was_skipped(tmp_path, capsys):
    """The flag the skip line names is for the policy skipped (it said bayes-open-loop for
    bayes-open-loop-brute too), and the Python advice is not left in the line."""
    path = tmp_path / "g.json"
    sh_opt.write(sh_opt.generate(5, seed=1), path)
    for name in ("bayes-open-loop-brute", "bayes-open-loop"):
        assert main(["batch", str(path), "--policy", name, "--policy", "proximity",
                     "--policy-param", f"{name}.max_nodes=2", "--no-progress"]) == 0
        line = next(t for t in capsys.readouterr().err.splitlines() if "skipped" in t)
        assert line.endswith(f"; on the command line: --policy-param {name}.max_nodes=N")
        assert "if you mean it" not in line
