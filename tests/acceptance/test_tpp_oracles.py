"""``sh-opt tpp solve`` against a brute force over market subsets and orders.

The files are written in TPPLIB's layout to a temporary folder (never shipped), with seeds
7401-7410 that the repository never used: capacitated and not, closed tours and open paths
(``--open``). The brute force (``oracles.tpp_optimum``) and the distance rule
(``floor(sqrt(dx^2 + dy^2))``, ``../shared/tpplib/README.md``) import nothing from ``sh_opt``.
"""

from __future__ import annotations

import json
import math

import pytest
from oracles import random_tpp, tpp_optimum, truncated_euclidean

from sh_opt import cli
from sh_opt.tpp import read_tpp

#: (seed, markets, products, capacitated)
CASES = [
    (7401, 5, 3, True),
    (7402, 5, 3, False),
    (7403, 6, 4, True),
    (7404, 6, 4, False),
    (7405, 7, 3, True),
    (7406, 7, 5, False),
    (7407, 4, 4, True),
    (7408, 6, 2, True),
]
IDS = [f"s{s}-{m}m{k}p-{'cap' if c else 'unc'}" for s, m, k, c in CASES]


@pytest.fixture(scope="module", params=CASES, ids=IDS)
def tpp_file(request, tmp_path_factory):
    seed, markets, products, cap = request.param
    text, parts = random_tpp(seed, n_markets=markets, n_products=products, capacitated=cap)
    path = tmp_path_factory.mktemp("tpp") / f"oracle.{seed}.tpp"
    path.write_text(text)
    return path, parts


def test_oracle_distance_rule_by_hand():
    """3-4-5 gives 5; (0,0)-(1,1) gives floor(1.414) = 1, not TSPLIB's nint."""
    assert truncated_euclidean((0, 0), (3, 4)) == 5
    assert truncated_euclidean((0, 0), (1, 1)) == 1
    assert truncated_euclidean((0, 0), (1, 2)) == 2  # sqrt(5) = 2.236


def test_oracle_brute_force_by_hand():
    """Depot at 0, one product sold at 1 (price 5) and 2 (price 1), both on a line."""
    coords = [(0, 0), (10, 0), (20, 0)]
    offers = {1: {1: (5, 1)}, 2: {1: (1, 1)}}
    # closed: via 1 costs 20 + 5 = 25, via 2 costs 40 + 1 = 41; open: 15 against 21
    assert tpp_optimum(coords, {1: 1}, offers) == 25
    assert tpp_optimum(coords, {1: 1}, offers, closed=False) == 15
    # demand 2 needs both markets: tour 40, purchase 6
    offers = {1: {1: (5, 1)}, 2: {1: (1, 1)}}
    assert tpp_optimum(coords, {1: 2}, offers) == 46


def test_the_reader_uses_truncated_euclidean_distances(tpp_file):
    """``read_tpp``'s distances are the floor rule, which the cases make differ from nint."""
    path, parts = tpp_file
    tpp = read_tpp(path)
    coords = parts["coords"]
    n = len(coords)
    want = [[truncated_euclidean(coords[i], coords[j]) for j in range(n)] for i in range(n)]
    assert [[int(x) for x in row] for row in tpp.dist] == want
    nint = [[round(math.dist(coords[i], coords[j])) for j in range(n)] for i in range(n)]
    assert nint != want


@pytest.mark.parametrize("open_path", [False, True], ids=["closed", "open"])
def test_tpp_solve_equals_the_brute_force(tpp_file, open_path, capsys):
    """``sh-opt tpp solve FILE --json [--open]`` proves the brute force's optimum."""
    path, parts = tpp_file
    want = tpp_optimum(**parts, closed=not open_path)
    argv = ["tpp", "solve", str(path), "--json", "--time-limit", "60"]
    assert cli.main(argv + (["--open"] if open_path else [])) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal", out
    assert out["cost"] == want, (out["cost"], want)
    assert out["routing_cost"] + out["purchase_cost"] == out["cost"]
    assert out["open"] is open_path
