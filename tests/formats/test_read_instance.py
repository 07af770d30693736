"""`read_instance`: every command that needs a hunt can take a TPPLIB file."""

from __future__ import annotations

from pathlib import Path

import pytest

import sh_opt
from sh_opt.cli import main
from sh_opt.errors import FormatError
from sh_opt.formats import Format, register_format

TPP = Path(__file__).parents[1] / "data" / "tpp"


def _a_good_tpp() -> Path:
    files = sorted(p for p in TPP.glob("*.tpp") if not p.name.startswith("bad"))
    assert files, "tests/data/tpp holds good .tpp files"
    return files[0]


def test_read_instance_converts_a_tpp_file_with_the_default_rule():
    """A .tpp file becomes the hunt that sh_opt.tpp.to_hunt gives with its defaults."""
    path = _a_good_tpp()
    hunt = sh_opt.read_instance(path)
    assert isinstance(hunt, sh_opt.Instance)
    assert hunt == sh_opt.tpp.to_hunt(sh_opt.tpp.read_tpp(path)) == sh_opt.read(path)


def test_read_instance_returns_a_hunt_file_as_it_is(tmp_path):
    """A hunt format is read unchanged."""
    inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"1": 1.0}}, name="two")
    sh_opt.write(inst, tmp_path / "two.json")
    assert sh_opt.read_instance(tmp_path / "two.json") == inst


def test_a_format_without_a_conversion_is_refused_by_name(tmp_path, monkeypatch):
    """A reader of another problem kind with no default conversion gives a clear error."""
    # a registry of this test's own, so the test format does not outlive it
    monkeypatch.setattr(sh_opt.formats.registry, "_FORMATS", dict(sh_opt.formats.formats()))
    register_format(Format("opaque-test", (".opaque",), lambda text, src: object(), None))
    (tmp_path / "x.opaque").write_text("anything", encoding="utf-8")
    with pytest.raises(FormatError, match=r"x\.opaque: a 'opaque-test' file is not a scavenger"):
        sh_opt.read_instance(tmp_path / "x.opaque")


@pytest.mark.parametrize("command", [["info"], ["evaluate", "--policy", "proximity"]])
def test_hunt_commands_accept_a_tpp_file(command, capsys):
    """`sh-opt info` and `sh-opt evaluate` on a .tpp file work (no traceback)."""
    path = _a_good_tpp()
    code = main([command[0], str(path), *command[1:]])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "softmax" in out.out


def test_demo_accepts_a_tpp_instance(capsys):
    """`sh-opt demo --instance X.tpp` runs on the default conversion (it crashed with an
    AttributeError on the raw TPP)."""
    path = _a_good_tpp()
    code = main(["demo", "--instance", str(path), "--hunts", "5", "--policy", "proximity"])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert out.out.splitlines()[0].startswith(f"{sh_opt.read_instance(path).name}: ")
    assert "proximity" in out.out
