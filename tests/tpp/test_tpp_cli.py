"""``sh-opt tpp solve`` / ``sh-opt tpp info``: output keys, values and errors."""

from __future__ import annotations

import json
from pathlib import Path

from sh_opt.cli import main

DATA = Path(__file__).parents[1] / "data" / "tpp"


def test_solve_json_has_the_documented_keys_and_the_optimum(capsys):
    """--json prints one object per file with cost, bound, status, costs, tour, time."""
    assert main(["tpp", "solve", "--json", str(DATA / "tiny.tpp"), str(DATA / "tiny_cap.tpp")]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["instance"] for r in rows] == ["tiny", "tiny_cap"]
    for key in ("instance", "cost", "lower_bound", "status", "routing_cost",
                "purchase_cost", "tour", "runtime_s", "gap", "tour_ids"):
        assert key in rows[0]
    assert rows[0]["cost"] == 17 and rows[0]["status"] == "optimal"
    assert rows[0]["tour"] == [0, 2] and rows[0]["tour_ids"] == [1, 3]
    assert rows[1]["cost"] == 20 and rows[1]["lower_bound"] == 20


def test_solve_open_path_and_text_table(capsys):
    """--open solves the scavenger-hunt variant: tiny costs 11 (depot -> market 3)."""
    assert main(["tpp", "solve", "--open", str(DATA / "tiny.tpp")]) == 0
    out = capsys.readouterr().out
    assert "cost=11 " in out and "status=optimal" in out


def test_info_counts_triangle_violations(capsys):
    """tiny.tpp under floor has no triangle violation; the summary lists nodes and products."""
    assert main(["tpp", "info", "--json", str(DATA / "tiny.tpp")]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row["nodes"] == 4 and row["products"] == 2 and row["triangle_violations"] == 0
    assert row["capacitated"] is False and row["offers"] == 4


def test_malformed_file_is_one_error_line_and_exit_2(capsys):
    """A bad file prints 'sh-opt: error: FILE:LINE: message' and exits with 2."""
    assert main(["tpp", "solve", str(DATA / "bad_offer_product.tpp")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("sh-opt: error: ") and "bad_offer_product.tpp:19:" in err


def test_bad_time_limit_is_a_usage_error(capsys):
    """--time-limit 0 is rejected with the value named."""
    assert main(["tpp", "solve", "--time-limit", "0", str(DATA / "tiny.tpp")]) == 2
    assert "time_limit=0.0 not understood" in capsys.readouterr().err


def test_solve_out_writes_the_json_list_atomically(tmp_path, capsys):
    """--out FILE holds one object per file (the to_dict names): the object for one file, a
    list for several, as ``sh-opt solve --out``; an unwritable --out is refused before solving
    (exit 2, one line) and leaves nothing behind."""
    one = tmp_path / "one.json"
    assert main(["tpp", "solve", str(DATA / "tiny.tpp"), "--out", str(one)]) == 0
    row = json.loads(one.read_text())
    assert isinstance(row, dict) and row["instance"] == "tiny" and row["cost"] == 17
    one.unlink()
    out = tmp_path / "r.json"
    assert main(["tpp", "solve", str(DATA / "tiny.tpp"), str(DATA / "tiny_cap.tpp"),
                 "--out", str(out)]) == 0
    rows = json.loads(out.read_text())
    assert [r["instance"] for r in rows] == ["tiny", "tiny_cap"]
    assert rows[0]["cost"] == 17 and rows[0]["status"] == "optimal" and "runtime_s" in rows[0]
    assert [p.name for p in tmp_path.iterdir()] == ["r.json"]  # no temporary file left
    capsys.readouterr()
    bad = tmp_path / "missing" / "r.json"
    assert main(["tpp", "solve", str(DATA / "tiny.tpp"), "--out", str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert str(bad) in captured.err and "no folder" in captured.err
    assert not bad.parent.exists()


def test_solve_help_prints_and_names_the_tree_rule(capsys):
    """``sh-opt tpp solve --help`` exits 0 and states the ``--tree auto`` rule (its help
    text had a bare ``%`` that made argparse raise ValueError)."""
    import pytest

    with pytest.raises(SystemExit) as exc:
        main(["tpp", "solve", "--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "below 1.5% or above 9%" in out
