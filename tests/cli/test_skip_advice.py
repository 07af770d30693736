"""A policy refused for too many candidate nodes used to tell simulate and evaluate users to
"raise max_nodes", which neither command can do: the message now says what can be done, on
the command line (``sh-opt batch --policy-param``) and from Python (the keyword)."""

from __future__ import annotations

import pytest

import sh_opt
from sh_opt.cli import build_parser, main
from sh_opt.policies import get

BRUTE = "bayes-open-loop-brute"  # at most 8 candidate nodes by default
ADVICE = (f"has no option for max_nodes: run sh-opt batch PATH --policy {BRUTE} --policy-param "
          f"{BRUTE}.max_nodes=N, or from Python pass sh_opt.policies.get('{BRUTE}', max_nodes=N)")


@pytest.fixture
def twelve(tmp_path):
    inst = sh_opt.generate(12, n_objects=6, min_locations=3, seed=3)
    assert len(inst.support - {inst.start}) > 8
    path = tmp_path / "twelve.json"
    sh_opt.write(inst, path)
    return str(path)


@pytest.mark.parametrize("command", ["simulate", "evaluate"])
@pytest.mark.parametrize(("others", "code", "head"), [
    (["--policy", "proximity"], 1, f"sh-opt: policy '{BRUTE}' skipped: "),  # skipped
    ([], 2, "sh-opt: error: "),  # the only policy asked for: an error
])
def test_too_many_nodes_says_what_the_command_line_can_do(twelve, capsys, command, others,
                                                          code, head):
    hunts = ["--hunts", "5"] if command == "simulate" else []  # evaluate: exact, no hunts
    assert main([command, twelve, "--policy", BRUTE, *others, *hunts]) == code
    line = next(t for t in capsys.readouterr().err.splitlines() if BRUTE in t)
    assert line.startswith(head)
    assert "exceed max_nodes=8" in line and "raise max_nodes" not in line
    assert line.endswith(f"; sh-opt {command} {ADVICE}")


def test_the_advice_is_true(tmp_path):
    """The batch option it names parses, and the Python keyword lifts the limit."""
    args = build_parser().parse_args(["batch", "x.json", "--policy", BRUTE,
                                      "--policy-param", f"{BRUTE}.max_nodes=12"])
    assert args.policy_param == [(BRUTE, "max_nodes", 12)]
    inst = sh_opt.generate(5, seed=1)
    with pytest.raises(sh_opt.PolicyError, match="raise max_nodes if you mean it"):
        sh_opt.simulate(inst, [get(BRUTE, max_nodes=2)], 3)  # Python keeps the keyword advice
    assert len(sh_opt.simulate(inst, [get(BRUTE, max_nodes=4)], 3)) == 3
