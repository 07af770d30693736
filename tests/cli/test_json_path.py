"""Every file-reading command's ``--json`` names its input file ``path``, the file as given.

``formulations/vocabulary.md`` ("The input file"): ``path`` is the file as given on the
command line (POSIX form), beside ``instance`` (the instance's name; ``info`` describes the
instance with the file format's own ``name``). ``bound`` and ``demo`` had ``path``; ``solve``,
``evaluate``, ``simulate``, ``info`` and ``tpp solve``/``tpp info`` had nothing. No key was
renamed, so no alias is needed.
"""

from __future__ import annotations

import json
import shutil

import pytest
from _paths import REPO

from sh_opt import cli

LAB = REPO / "instances" / "paper" / "lab.json"
TINY_TPP = REPO / "tests" / "data" / "tpp" / "tiny.tpp"

HUNT_COMMANDS = {
    "solve": ["solve", "{f}", "--json"],
    "bound": ["bound", "{f}", "--json", "--time-limit", "2"],
    "evaluate": ["evaluate", "{f}", "--policy", "proximity", "--policy", "salesman", "--json"],
    "simulate": ["simulate", "{f}", "--policy", "proximity", "--hunts", "20", "--json"],
    "info": ["info", "{f}", "--json"],
    "validate": ["validate", "{f}", "--json"],
    "demo": ["demo", "--instance", "{f}", "--policy", "proximity", "--hunts", "20", "--json"],
}


def _records(argv: list[str], capsys) -> list[dict]:
    assert cli.main(argv) == 0, argv
    out = capsys.readouterr().out
    try:
        data = json.loads(out)
    except json.JSONDecodeError:  # one JSON object per line (bound, tpp)
        data = [json.loads(line) for line in out.splitlines() if line.strip()]
    return data if isinstance(data, list) else [data]


@pytest.fixture
def here(tmp_path, monkeypatch):
    """A folder with ``maps/lab.json`` and ``maps/tiny.tpp``, made the current folder."""
    (tmp_path / "maps").mkdir()
    shutil.copy(LAB, tmp_path / "maps" / "lab.json")
    shutil.copy(TINY_TPP, tmp_path / "maps" / "tiny.tpp")
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.mark.parametrize("command", sorted(HUNT_COMMANDS))
def test_every_hunt_command_names_its_file_path_as_given(command, here, capsys):
    """``maps/lab.json`` comes back as ``"path": "maps/lab.json"`` in every record."""
    argv = [a.format(f="maps/lab.json") for a in HUNT_COMMANDS[command]]
    recs = _records(argv, capsys)
    assert recs
    for rec in recs:
        assert rec["path"] == "maps/lab.json", (command, rec.get("path"))
        name_key = "name" if command in ("info", "validate") else "instance"
        assert rec[name_key] == "lab"
        assert "file" not in rec and "source" not in rec


@pytest.mark.parametrize("sub", ["solve", "info"])
def test_tpp_commands_name_their_file_path_too(sub, here, capsys):
    for rec in _records(["tpp", sub, "maps/tiny.tpp", "--json"], capsys):
        assert rec["path"] == "maps/tiny.tpp"
        assert rec["instance"]


def test_several_files_each_record_names_its_own_file(here, capsys):
    """Two files to ``solve``: the array's records name their files in order; ``--out`` too."""
    shutil.copy(here / "maps" / "lab.json", here / "maps" / "lab2.json")
    argv = ["solve", "maps/lab.json", "./maps/lab2.json", "--json", "--out", "r.json"]
    recs = _records(argv, capsys)
    assert [r["path"] for r in recs] == ["maps/lab.json", "maps/lab2.json"]
    written = json.loads((here / "r.json").read_text(encoding="utf-8"))
    assert [r["path"] for r in written] == ["maps/lab.json", "maps/lab2.json"]


def test_the_decision_is_written_in_the_vocabulary():
    text = (REPO / "formulations" / "vocabulary.md").read_text(encoding="utf-8")
    assert "## The input file: `path`" in text
