"""An output path that cannot be written is refused before any work: exit 2, one error line,
nothing on stdout and no file (`bound --out nodir/b.json` used to print its bound, then fail;
`solve` solved for its whole time limit first; `batch --out nodir/x.csv` created the folder);
and `evaluate --out x.parquet` is Parquet."""

from __future__ import annotations

import importlib
from pathlib import Path

import pytest

from sh_opt.cli import main

LAB = str(Path(__file__).parents[2] / "instances" / "paper" / "lab.json")


def _must_not_run(*args, **kwargs):
    raise AssertionError("the work started although the output cannot be written")


@pytest.fixture
def no_work(monkeypatch):
    for module, name in [("sh_opt.exact.bound", "bound"), ("sh_opt.exact.solve", "solve"),
                         ("sh_opt.cli.evaluate", "evaluate"), ("sh_opt.cli.simulate", "simulate"),
                         ("sh_opt.batch.runner", "run_batch")]:
        monkeypatch.setattr(importlib.import_module(module), name, _must_not_run)


@pytest.mark.parametrize(("argv", "target"), [
    (["bound", LAB, "--time-limit", "1", "--out", "nodir/b.json"], "nodir/b.json"),
    (["solve", LAB, "--time-limit", "1", "--out", "nodir/r.json"], "nodir/r.json"),
    (["solve", LAB, "--time-limit", "1", "--save-policy", "nodir/p.npz"], "nodir/p.npz"),
    (["evaluate", LAB, "--policy", "prob-prox", "--out", "nodir/e.json"], "nodir/e.json"),
    (["simulate", LAB, "--policy", "prob-prox", "--hunts", "10", "--out", "nodir/h.csv"],
     "nodir/h.csv"),
    # batch too (it created the folder): a mistyped folder would start afresh, not resume
    (["batch", LAB, "--policy", "prob-prox", "--no-progress", "--out", "nodir/x.csv"],
     "nodir/x.csv"),
    (["batch", LAB, "--policy", "prob-prox", "--no-progress", "--out", "nodir/x.parquet"],
     "nodir/x.parquet"),
])
def test_an_output_in_a_missing_folder_is_refused_before_any_work(
        argv, target, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.strip() == f"sh-opt: error: cannot write '{target}': no folder 'nodir'"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("command", [
    ["bound", LAB, "--time-limit", "1"],
    ["solve", LAB, "--time-limit", "1"],
    ["evaluate", LAB, "--policy", "prob-prox"],
    ["simulate", LAB, "--policy", "prob-prox", "--hunts", "10"],
    ["batch", LAB, "--policy", "prob-prox", "--no-progress"],
])
def test_an_output_that_is_a_folder_is_refused_before_any_work(
        command, tmp_path, monkeypatch, capsys, no_work):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "d").mkdir()
    assert main([*command, "--out", "d"]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and "is a folder" in err
    assert [p.name for p in tmp_path.iterdir()] == ["d"]


def test_evaluate_out_parquet_writes_parquet(tmp_path, capsys):
    """`evaluate --out e.parquet` writes Parquet, as `simulate --out` does (it wrote CSV text
    into the .parquet file), with the CSV's columns and values."""
    import pandas as pd

    pq, csv = tmp_path / "e.parquet", tmp_path / "e.csv"
    for out in (pq, csv):
        assert main(["evaluate", LAB, "--policy", "prob-prox", "--policy", "salesman",
                     "--out", str(out)]) == 0
    capsys.readouterr()
    got, want = pd.read_parquet(pq), pd.read_csv(csv)
    assert list(got.columns) == list(want.columns) and "distribution" not in got.columns
    assert got.policy.tolist() == ["prob-prox", "salesman"]
    assert got.expected_cost.tolist() == pytest.approx(want.expected_cost.tolist(), rel=1e-12)
