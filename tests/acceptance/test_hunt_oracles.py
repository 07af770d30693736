"""The hunt's exact numbers against references written from the problem definition alone.

``oracles.py`` imports nothing from ``sh_opt``: the Bayes optimum by plain recursion over
(node, observed nodes, consistent arrangements), the paper policies' expected costs by running
each rule on every arrangement, the perfect-information bound by enumerating open paths. The
hunts are drawn with seeds 7301-7312, which the repository never used: 4-6 nodes, 3-5 objects
with 2-3 placements over shared nodes, raw costs that break the triangle inequality, some
asymmetric, some with two-node placements, and a random start (an object may lie there).
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from oracles import Hunt, hunt_from_dict, random_hunt

import sh_opt
from sh_opt import cli

#: (seed, nodes, objects, max placements, asymmetric, multi-node placements)
CASES = [
    (7301, 4, 3, 2, False, False),
    (7302, 5, 3, 3, True, False),
    (7303, 5, 4, 2, False, True),
    (7304, 5, 4, 3, True, True),
    (7305, 6, 3, 3, False, False),
    (7306, 6, 4, 3, True, False),
    (7307, 6, 4, 2, False, True),
    (7308, 6, 5, 2, True, True),
    (7309, 5, 5, 3, False, False),
    (7310, 6, 5, 3, True, False),
    (7311, 4, 4, 3, True, True),
    (7312, 6, 3, 2, True, True),
]
IDS = [f"s{c[0]}-{c[1]}n{c[2]}o" for c in CASES]
RULES = ["proximity", "probability", "prob-prox", "bayes-open-loop", "offline-optimal"]
REL = 1e-9


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= REL * max(1.0, abs(a), abs(b))


@pytest.fixture(scope="module", params=CASES, ids=IDS)
def case(request) -> tuple[dict, Hunt, float]:
    seed, n, k, places, asym, multi = request.param
    data = random_hunt(seed, n_nodes=n, n_objects=k, max_places=places, asymmetric=asym,
                       multi_node=multi)
    hunt = hunt_from_dict(data)
    return data, hunt, hunt.optimum()


def test_the_oracle_hunts_are_what_the_docstring_says():
    """The cases break the triangle inequality, include asymmetric ones and shared nodes."""
    non_metric = asym = shared = 0
    for seed, n, k, places, a, multi in CASES:
        data = random_hunt(seed, n_nodes=n, n_objects=k, max_places=places, asymmetric=a,
                           multi_node=multi)
        m = data["costs"]["matrix"]
        asym += any(m[i][j] != m[j][i] for i in range(n) for j in range(n))
        non_metric += any(m[i][j] > m[i][h] + m[h][j] + 1e-9
                          for i in range(n) for j in range(n) for h in range(n))
        nodes = [tuple(pl["nodes"]) for o in data["objects"] for pl in o["placements"]]
        flat = [x for pl in nodes for x in pl]
        shared += len(flat) > len(set(flat))
    assert non_metric == len(CASES) and asym >= 6 and shared == len(CASES)


def test_oracle_by_hand_on_a_line():
    """The oracle itself on a case small enough to do by hand: one object at b or c."""
    # a -1- b -1- c, start a; mug at b (0.5) or c (0.5): go to b (1), then c (1) if absent.
    hunt = Hunt([[0, 1, 2], [1, 0, 1], [2, 1, 0]], 0,
                [[(frozenset([1]), 0.5), (frozenset([2]), 0.5)]])
    assert hunt.optimum() == pytest.approx(1 + 0.5 * 1)
    assert hunt.perfect_information() == pytest.approx(0.5 * 1 + 0.5 * 2)
    # a non-metric matrix: the direct a -> c (10) is replaced by a -> b -> c (2)
    assert Hunt([[0, 1, 10], [1, 0, 1], [10, 1, 0]], 0, [[(frozenset([2]), 1.0)]]).optimum() == 2


def test_solve_equals_the_recursion(case):
    """``sh_opt.solve`` proves the optimum the plain recursion computes."""
    data, _, opt = case
    res = sh_opt.solve(sh_opt.Instance.from_dict(data), time_limit=60)
    assert res.status == sh_opt.SolveStatus.OPTIMAL
    assert _close(res.expected_cost, opt), (res.expected_cost, opt)
    assert _close(res.lower_bound, opt)


@pytest.mark.parametrize("rule", RULES)
def test_evaluate_equals_the_enumeration_of_arrangements(case, rule):
    """Each paper policy's exact expected cost is the enumeration's, and never below the
    optimum; the offline optimum (perfect information) never above it."""
    data, hunt, opt = case
    got = sh_opt.evaluate(sh_opt.Instance.from_dict(data), rule).expected_cost
    want = hunt.evaluate(rule)
    assert _close(got, want), (rule, got, want)
    if rule == "offline-optimal":
        assert want <= opt * (1 + REL)
    else:
        assert want >= opt * (1 - REL)


def test_salesman_follows_one_of_the_shortest_paths(case):
    """The README does not say which shortest path ``salesman`` takes when several tie (two
    of these hunts have ties), so its value must be that of one of them."""
    data, hunt, _ = case
    got = sh_opt.evaluate(sh_opt.Instance.from_dict(data), "salesman").expected_cost
    values = [hunt.evaluate("salesman", tour) for tour in hunt.salesman_orders()]
    assert any(_close(got, v) for v in values), (got, values)


def test_bound_is_never_above_the_optimum(case):
    """``sh_opt.bound`` is a certified lower bound on the recursion's optimum."""
    data, hunt, opt = case
    res = sh_opt.bound(sh_opt.Instance.from_dict(data), time_limit=10)
    assert res.lower_bound <= opt * (1 + REL), (res.lower_bound, opt)
    assert res.lower_bound >= hunt.perfect_information() * (1 - REL)


def test_cli_solve_json_prints_the_optimum(case, tmp_path, capsys):
    """``sh-opt solve FILE --json`` (in process) prints the recursion's optimum."""
    data, _, opt = case
    path = tmp_path / "hunt.json"
    path.write_text(json.dumps(data))
    assert cli.main(["solve", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "optimal" and _close(out["expected_cost"], opt)


def test_the_installed_command_prints_the_optimum(tmp_path):
    """The same through the real ``sh-opt`` entry point, once, in a subprocess."""
    seed, n, k, places, asym, multi = CASES[3]
    data = random_hunt(seed, n_nodes=n, n_objects=k, max_places=places, asymmetric=asym,
                       multi_node=multi)
    path = tmp_path / "hunt.json"
    path.write_text(json.dumps(data))
    run = subprocess.run([sys.executable, "-m", "sh_opt", "solve", str(path), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert _close(json.loads(run.stdout)["expected_cost"], hunt_from_dict(data).optimum())
