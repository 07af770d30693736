"""Every reader, every file-reading sub-command: a bad file is one line on stderr, exit 2.

A new user's corrupt files (cut short, wrong field, wrong type, wrong count, binary) through
``info``, ``convert``, ``solve``, ``evaluate``, ``simulate``, ``bound`` (and ``tpp solve``
for ``.tpp``): the message names the file and the line or field, no traceback, and
``convert`` leaves nothing behind. ``validate`` reports on stdout, one line per file.
"""

from __future__ import annotations

import pytest
from _paths import REPO, TPPLIB

import sh_opt
from sh_opt import cli

LAB = (REPO / "instances/paper/lab.json").read_text()


def _tpp(name: str) -> str:
    path = TPPLIB / name
    if not path.is_file():
        pytest.skip(f"no {path}")
    return path.read_text()


def _graphml() -> str:
    from sh_opt.formats.graphml_format import dumps

    return dumps(sh_opt.read(REPO / "instances/paper/lab.json"))


#: (file name, content maker, fragment the one error line must hold)
CASES = [
    ("cut.json", lambda: LAB[: len(LAB) // 2], "cut.json:22: invalid JSON"),
    ("start.json", lambda: LAB.replace('"start": "fc"', '"start": 3'), "$.start"),
    ("field.json", lambda: LAB.replace('"name": "lab"', '"name": "lab", "colour": 1'),
     "'colour' was unexpected"),
    ("row.json", lambda: LAB.replace("[0.0, 18.7463, 25.2168, 26.6877, 19.2753, 17.2276, "
                                     "20.4678, 18.6199],", "[0.0, 18.7463],"),
     "costs.matrix[0]: expected 8 entries, got 2"),
    ("deep.json", lambda: "[" * 100_000 + "]" * 100_000, "nested too deeply"),
    ("cut.dat", lambda: "[map]\na* b 2\n[distr]\nm b 0.5 a", "cut.dat:4:"),
    ("noeof.tpp", lambda: _tpp("EEuclideo.50.50.2.tpp").replace("EOF", ""), "EOF"),
    ("dim.tpp", lambda: _tpp("EEuclideo.50.50.2.tpp").replace("DIMENSION : 50",
                                                               "DIMENSION : 60"),
     "DIMENSION = 60"),
    ("offers.tpp", lambda: _tpp("CapEuclideo.50.50.95.2.tpp").replace("\n2 24  ", "\n2 25  ", 1),
     "offers.tpp:112: market 2 announces 25 offers"),
    ("cut.graphml", lambda: _graphml()[: len(_graphml()) // 2], "cut.graphml:"),
    ("weight.graphml", lambda: _graphml().replace(">18.7463<", ">abc<", 1),
     "edge 'kitchen' - 'gc_middle': attribute 'weight' (double) cannot be read from 'abc'"),
    ("prior.graphml", lambda: _graphml().replace(">0.8<", ">most<", 1),
     "attribute 'p_plant' (double) cannot be read from 'most'"),
]
COMMANDS = [["info"], ["convert", "{out}"], ["solve", "--time-limit", "2"],
            ["evaluate", "--policy", "proximity"], ["simulate", "--hunts", "5"],
            ["bound", "--time-limit", "2"]]


@pytest.mark.parametrize("name,make,fragment", CASES, ids=[c[0] for c in CASES])
def test_a_bad_file_is_one_line_and_exit_2_everywhere(name, make, fragment, tmp_path, capsys):
    path = tmp_path / name
    path.write_text(make())
    out_file = tmp_path / "out.json"
    commands = COMMANDS + ([["tpp", "solve", "--time-limit", "2"]] if name.endswith(".tpp")
                           else [])
    for command in commands:
        verb = command[:2] if command[0] == "tpp" else command[:1]
        rest = [a.replace("{out}", str(out_file)) for a in command[len(verb):]]
        argv = verb + [str(path)] + rest
        code = cli.main(argv)
        _, err = capsys.readouterr()
        lines = err.strip().splitlines()
        assert code == 2, (argv, code, err)
        assert len(lines) == 1 and "Traceback" not in err, (argv, err)
        assert str(path) in lines[0] and fragment in lines[0], (argv, lines[0])
        assert not out_file.exists()
    assert cli.main(["validate", str(path)]) == 2
    out, _ = capsys.readouterr()
    assert fragment in out and len(out.strip().splitlines()) == 1
