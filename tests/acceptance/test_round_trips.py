"""Fresh instances (seeds 7801-7804, never used by the repository) through every documented
format on the command line, and a fresh TPPLIB file through ``convert``, checked against the
rule the README states (softmax over the 3 cheapest markets, beta = 1, truncated distances).
"""

from __future__ import annotations

import hashlib
import json
import math

import pytest
from oracles import random_tpp, truncated_euclidean

import sh_opt
from sh_opt import cli

SEEDS = [7801, 7802, 7803, 7804]


@pytest.mark.parametrize("seed", SEEDS)
def test_generate_then_every_format_and_back(seed, tmp_path, capsys):
    """generate -> .json; convert to .dat, dat-exp, .graphml and back to .json: the same
    instance, the same JSON document, the same exact expected cost."""
    first = tmp_path / "g.json"
    assert cli.main(["generate", "--nodes", "7", "--seed", str(seed), "--out", str(first)]) == 0
    again = tmp_path / "again.json"
    assert cli.main(["generate", "--nodes", "7", "--seed", str(seed), "--out", str(again)]) == 0
    assert first.read_bytes() == again.read_bytes()  # "same seed -> same bytes"
    inst = sh_opt.read(first)
    want = sh_opt.evaluate(inst, "prob-prox").expected_cost
    for target, extra in (("x.dat", []), ("x.exp", ["--to", "dat-exp"]), ("x.graphml", [])):
        mid, back = tmp_path / target, tmp_path / f"back-{target}.json"
        assert cli.main(["convert", str(first), str(mid), *extra]) == 0
        fmt = ["--from", "dat-exp"] if target.endswith(".exp") else []
        assert cli.main(["convert", str(mid), str(back), *fmt]) == 0
        got = sh_opt.read(back)
        assert got == inst, target
        # the same document (a .dat file sorts the metadata's keys: equal, not byte-equal)
        assert json.loads(back.read_text()) == json.loads(first.read_text()), target
        assert sh_opt.evaluate(got, "prob-prox").expected_cost == want
    capsys.readouterr()


def test_a_fresh_tpp_converts_by_the_documented_rule(tmp_path, capsys):
    """``convert X.tpp hunt.json --rule softmax --beta 1 --markets 3``: depot -> start,
    product -> object over its (at most) 3 cheapest markets with p proportional to
    exp(-price), floor distances, the source recorded by name and SHA-256."""
    text, parts = random_tpp(7805, n_markets=7, n_products=6, capacitated=False)
    src = tmp_path / "fresh.tpp"
    src.write_text(text)
    out = tmp_path / "hunt.json"
    assert cli.main(["convert", str(src), str(out), "--rule", "softmax", "--beta", "1",
                     "--markets", "3"]) == 0
    capsys.readouterr()
    data = json.loads(out.read_text())
    coords, offers = parts["coords"], parts["offers"]
    names = [n["name"] if isinstance(n, dict) else n for n in data["nodes"]]
    assert data["start"] == names[0]
    n = len(coords)
    matrix = data["costs"]["matrix"]
    assert all(matrix[i][j] == truncated_euclidean(coords[i], coords[j])
               for i in range(n) for j in range(n))
    assert data["metadata"]["source"]["sha256"] == hashlib.sha256(src.read_bytes()).hexdigest()
    assert len(data["objects"]) == len(parts["demand"])
    for k, obj in enumerate(data["objects"], start=1):
        sellers = sorted((offers[m][k][0], m) for m in offers if k in offers[m])
        prices = sorted(p for p, _ in sellers)[:3]
        got = {int(pl["nodes"][0]) - 1: pl["p"] for pl in obj["placements"]}
        assert sorted(offers[m][k][0] for m in got) == prices  # the 3 cheapest (ties aside)
        z = sum(math.exp(-(offers[m][k][0] - prices[0])) for m in got)
        for m, p in got.items():
            assert p == pytest.approx(math.exp(-(offers[m][k][0] - prices[0])) / z, rel=1e-9)


def test_the_readmes_demo_table_is_what_make_demo_prints(capsys):
    """Every row of the README's ``make demo`` table is the demo's output to the digit
    and the table has every row the demo prints (deterministic: seed 0)."""
    import re

    from _paths import REPO

    text = (REPO / "README.md").read_text("utf-8")
    block = re.search(r"`make demo` prints.*?```\n(.*?)```", text, re.S).group(1)
    readme = {line.split()[0]: line.split() for line in block.splitlines()[2:] if line.strip()}
    assert cli.main(["demo"]) == 0
    out = capsys.readouterr().out
    table = out.split("\n\n", 1)[1]
    demo = {line.split()[0]: line.split() for line in table.splitlines()[2:] if line.strip()}
    assert len(readme) >= 10
    assert set(readme) == set(demo)
    for name, row in readme.items():
        assert demo[name] == row, (name, demo[name], row)
