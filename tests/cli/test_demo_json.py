"""``sh-opt demo --json``: rows keyed by the vocabulary's names, the old labels one release."""

from __future__ import annotations

import json

import pytest
from _paths import REPO

import sh_opt
from sh_opt import cli
from sh_opt.cli.demo import LABELS, OLD_ROW_KEYS, json_rows
from sh_opt.stats import summarize

NEW = ["mc_expected_cost", "mc_ci95_low", "mc_ci95_high", "mc_visits", "exact_expected_cost",
       "exact_std"]
OLD = ["mc mean", "mc 95% low", "mc 95% high", "mc visits", "exact mean", "exact std"]


def _demo(argv, capsys) -> dict:
    assert cli.main(["demo", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_demo_rows_carry_the_vocabulary_names_with_the_librarys_numbers(lab_file, capsys):
    """Each new key holds the number the library computes for it (same seed, same hunts)."""
    out = _demo(["--instance", str(lab_file), "--policy", "prob-prox", "--hunts", "120",
                 "--seed", "4"], capsys)
    (row,) = out["rows"]
    assert list(row) == ["policy", *NEW, *OLD]
    inst = sh_opt.read(lab_file)
    df = sh_opt.simulate(inst, "prob-prox", 120, 4)
    s = summarize(df).iloc[0]
    ev = sh_opt.evaluate(inst, "prob-prox")
    assert row["policy"] == "prob-prox"
    assert row["mc_expected_cost"] == pytest.approx(df.cost.mean(), rel=1e-12)
    assert (row["mc_ci95_low"], row["mc_ci95_high"]) == pytest.approx(
        (s["ci95_low"], s["ci95_high"]), rel=1e-12)
    assert row["mc_ci95_low"] < row["mc_expected_cost"] < row["mc_ci95_high"]
    assert row["mc_visits"] == pytest.approx(df.visits.mean(), rel=1e-12)
    assert row["exact_expected_cost"] == pytest.approx(ev.expected_cost, rel=1e-12)
    assert row["exact_std"] == pytest.approx(ev.std, rel=1e-12)


def test_demo_rows_keep_the_old_label_keys_as_deprecated_aliases(lab_file, capsys):
    """Every old key is written beside its new one with the same value, as hunts/n_hunts."""
    out = _demo(["--instance", str(lab_file), "--policy", "proximity", "--policy",
                 "salesman", "--hunts", "40"], capsys)
    assert out["n_hunts"] == out["hunts"] == 40
    assert OLD_ROW_KEYS == dict(zip(NEW, OLD, strict=True))
    for row in out["rows"]:
        for new, old in OLD_ROW_KEYS.items():
            assert row[old] == row[new], (row["policy"], old)


def test_the_printed_demo_table_keeps_its_short_labels(lab_file, capsys):
    """Only the JSON keys changed: the table's header is the labels, in order."""
    assert cli.main(["demo", "--instance", str(lab_file), "--policy", "proximity",
                     "--hunts", "30"]) == 0
    header = capsys.readouterr().out.splitlines()[2]
    assert header.split("  ")[0].strip() == "policy"
    assert [h.strip() for h in header.split("  ") if h.strip()] == ["policy", *OLD]
    assert [LABELS[k] for k in NEW] == OLD


def test_json_rows_write_nan_as_null_and_alias_only_the_old_columns():
    """A skipped policy's empty cells are null under both names; a new builder's column has
    no alias."""
    import pandas as pd

    t = pd.DataFrame({"policy": ["a"], "exact_std": [float("nan")], "extra": [2]})
    assert json_rows(t) == [{"policy": "a", "exact_std": None, "extra": 2, "exact std": None}]


def test_every_demo_key_is_written_down_in_the_vocabulary():
    """formulations/vocabulary.md lists each new key and the old label it replaces."""
    text = (REPO / "formulations" / "vocabulary.md").read_text(encoding="utf-8")
    for new, old in OLD_ROW_KEYS.items():
        assert f"`{new}`" in text and f'`"{old}"`' in text, new
