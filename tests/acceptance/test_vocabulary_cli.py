"""One vocabulary from the library to ``--json`` to the batch file, sub-command by sub-command.

``formulations/vocabulary.md``: ``expected_cost``, ``cost``, ``lower_bound``, ``gap``,
``status`` (a ``SolveStatus`` value), ``method``, ``runtime_s``, ``decision_time_s``,
``n_hunts``; the old names (``value``, ``objective``, ``solve_time_s``, ``hunts``, the statuses
``time_limit`` and ``not_solved``) appear nowhere but where an alias is documented.
"""

from __future__ import annotations

import json

import pandas as pd
import pytest
from _paths import REPO

import sh_opt
from sh_opt import cli

LAB = str(REPO / "instances/paper/lab.json")
OLD = {"value", "objective", "solve_time_s", "hunts", "time_limit", "not_solved"}
STATUSES = {s.value for s in sh_opt.SolveStatus}


def _json(argv, capsys):
    assert cli.main(argv) == 0, argv
    return json.loads(capsys.readouterr().out)


def _keys(obj) -> set[str]:
    if isinstance(obj, list):
        return set().union(*(_keys(x) for x in obj)) if obj else set()
    if isinstance(obj, dict):
        return set(obj) | set().union(*(_keys(v) for v in obj.values()))
    return set()


def _statuses(obj) -> list[str]:
    if isinstance(obj, list):
        return [s for x in obj for s in _statuses(x)]
    if isinstance(obj, dict):
        out = [obj["status"]] if "status" in obj else []
        return out + [s for v in obj.values() for s in _statuses(v)]
    return []


@pytest.mark.parametrize("argv", [
    ["solve", LAB, "--json"],
    ["bound", LAB, "--json", "--time-limit", "5"],
    ["evaluate", LAB, "--policy", "prob-prox", "--json"],
    ["simulate", LAB, "--policy", "prob-prox", "--hunts", "50", "--json"],
], ids=lambda a: a[0])
def test_result_commands_speak_the_vocabulary(argv, capsys):
    out = _json(argv, capsys)
    keys = _keys(out)
    assert not keys & OLD, keys & OLD
    assert set(_statuses(out)) <= STATUSES
    assert {"expected_cost", "lower_bound"} & keys


def test_the_demo_says_n_hunts(capsys):
    """``demo --json`` printed ``hunts``; ``n_hunts`` now, ``hunts`` its one-release alias."""
    out = _json(["demo", "--policy", "proximity", "--hunts", "20", "--json"], capsys)
    assert out["n_hunts"] == 20 and out["hunts"] == 20


def test_cli_json_is_the_librarys_to_dict(capsys):
    """``solve`` and ``bound`` print their result's ``to_dict()`` (same keys, same numbers)."""
    inst = sh_opt.read(LAB)
    lib = sh_opt.solve(inst).to_dict()
    cli_out = _json(["solve", LAB, "--json"], capsys)
    assert set(lib) <= set(cli_out)
    for key in ("expected_cost", "lower_bound", "gap", "status", "method"):
        assert cli_out[key] == lib[key], key
    lib_b = sh_opt.bound(inst, time_limit=5).to_dict()
    cli_b = _json(["bound", LAB, "--json", "--time-limit", "5"], capsys)
    assert set(lib_b) <= set(cli_b)
    assert cli_b["lower_bound"] == lib_b["lower_bound"] and cli_b["status"] == lib_b["status"]
    ev = sh_opt.evaluate(inst, "prob-prox").to_dict()
    cli_e = _json(["evaluate", LAB, "--policy", "prob-prox", "--json"], capsys)[0]
    assert set(ev) <= set(cli_e) and cli_e["expected_cost"] == ev["expected_cost"]


def test_the_batch_file_speaks_it_too(tmp_path, capsys):
    """Parquet and CSV rows: the documented columns, statuses from the one enum, read back."""
    folder = tmp_path / "in"
    folder.mkdir()
    sh_opt.write(sh_opt.generate(6, seed=7601), folder / "a.json")
    for out in ("r.parquet", "r.csv"):
        path = tmp_path / out
        assert cli.main(["batch", str(folder), "--policy", "prob-prox", "--policy", "optimal",
                         "--out", str(path)]) == 0
        capsys.readouterr()
        df = pd.read_parquet(path) if out.endswith("parquet") else pd.read_csv(path)
        assert not set(df.columns) & OLD
        assert {"expected_cost", "lower_bound", "status", "method", "runtime_s",
                "decision_time_s", "n_hunts"} <= set(df.columns)
        assert set(df.status) <= STATUSES
        assert (df.status == sh_opt.SolveStatus.OPTIMAL).sum() == 1
