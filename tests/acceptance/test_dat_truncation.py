"""A ``.dat`` file cut at a line boundary is refused wherever the format can tell.

The format has no end marker. What it declares is checked (``sh_opt/formats/dat_parse.py``,
"Truncation"): an ``[obj]`` declaration without its ``[distr]`` line, and the ``#@objects K``
count that files written by sh_opt carry. So every cut of a file sh_opt wrote is refused or
reads back the very same instance (a cut that drops only an ``[hunt]`` list naming every
object). The paper's ``bwi.dat`` variant declares no count, and a cut ``[hunt]`` list is a
hunt of fewer objects: those stay undetectable (tested below as such, so that the day they
become detectable this test says so).
"""

from __future__ import annotations

import pytest
from _paths import ABSIM, REPO

import sh_opt
from sh_opt import cli
from sh_opt.errors import FormatError, InstanceError
from sh_opt.formats.dat_format import dumps, dumps_exp, loads

BAD = (FormatError, InstanceError)


def _instances():
    lab = sh_opt.read(REPO / "instances/paper/lab.json")
    data = sh_opt.read(REPO / "instances/paper/lab_incomplete.json").to_dict()
    data["arrangements"] = data["arrangements"][:1]  # .dat holds one arrangement
    return [("lab", lab), ("generated-7501", sh_opt.generate(7, seed=7501)),
            ("lab_incomplete-arr", sh_opt.Instance.from_dict(data))]


@pytest.mark.parametrize("variant", ["dat", "dat-exp"])
@pytest.mark.parametrize("name,inst", _instances(), ids=[n for n, _ in _instances()])
def test_every_cut_of_a_written_file_is_refused_or_the_same(name, inst, variant):
    """Cut after every line: refused with the file's name, or read back unchanged."""
    text = (dumps if variant == "dat" else dumps_exp)(inst)
    full = loads(text, "x.dat")
    lines = text.splitlines(keepends=True)
    for cut in range(1, len(lines)):
        part = "".join(lines[:cut])
        try:
            got = loads(part, "cut.dat")
        except BAD as exc:
            assert "cut.dat" in str(exc)
            continue
        assert got == full, f"{name} {variant}: cut after line {cut} read a different hunt"


def test_a_wrong_object_count_names_the_directive_line():
    """``#@objects`` disagreeing with the file is refused at its line."""
    text = dumps(sh_opt.generate(5, seed=7502))
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if line.startswith("#@objects"))
    lines[at] = "#@objects 9"
    with pytest.raises(FormatError, match=rf"w\.dat:{at + 1}: .*declares 9 objects"):
        loads("\n".join(lines) + "\n", "w.dat")
    lines[at] = "#@objects many"
    with pytest.raises(FormatError, match="expects a count"):
        loads("\n".join(lines) + "\n", "w.dat")


def test_a_file_without_the_directive_still_reads():
    """The paper's files (no ``#@objects``) read as before."""
    text = "".join(line + "\n" for line in dumps(sh_opt.generate(5, seed=7503)).splitlines()
                   if not line.startswith("#@objects"))
    assert loads(text, "old.dat").n_objects >= 1


@pytest.mark.skipif(not (ABSIM / "exp.dat").is_file(), reason=f"no {ABSIM}/exp.dat")
def test_the_papers_exp_file_cut_inside_distr_is_refused():
    """exp.dat declares four objects in [obj]: a cut inside [distr] names the missing one."""
    lines = (ABSIM / "exp.dat").read_text().splitlines(keepends=True)
    first = next(i for i, line in enumerate(lines) if line.startswith("[distr]"))
    for cut in range(first + 1, first + 4):  # after the header and 1-2 [distr] lines
        with pytest.raises(FormatError, match=r"exp\.dat:\d+: object .* no \[distr\] line"):
            loads("".join(lines[:cut]), "exp.dat")


@pytest.mark.skipif(not (ABSIM / "bwi.dat").is_file(), reason=f"no {ABSIM}/bwi.dat")
def test_what_stays_undetectable_in_the_papers_files():
    """bwi.dat cut before its last [distr] line reads a hunt of three objects: the format
    declares nothing to check it against (documented in dat_parse)."""
    lines = (ABSIM / "bwi.dat").read_text().splitlines(keepends=True)
    assert loads("".join(lines[:-1]), "bwi.dat").n_objects == 3


def test_the_cli_refuses_a_cut_file_with_one_line(tmp_path, capsys):
    """``sh-opt validate`` / ``convert`` on a cut file: exit 2, one line, nothing written."""
    text = dumps(sh_opt.generate(6, seed=7504))
    cut = tmp_path / "cut.dat"
    cut.write_text("".join(text.splitlines(keepends=True)[:-1]))
    assert cli.main(["validate", str(cut)]) == 2
    out, err = capsys.readouterr()
    assert "cut.dat" in out + err and "truncated" in out + err
    dest = tmp_path / "out.json"
    assert cli.main(["convert", str(cut), str(dest)]) == 2
    _, err = capsys.readouterr()
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not dest.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["cut.dat"]
