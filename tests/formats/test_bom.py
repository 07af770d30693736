"""A UTF-8 byte-order mark: one is dropped on purpose, in every format; two are refused.

The decision (audit7 B4, ``sh_opt/_io.py``): Python's ``json.loads`` refuses a BOM in text;
sh_opt's reader drops one leading mark deliberately (Windows editors write one, it holds no
content), for JSON, ``.dat``, ``.tpp`` and GraphML alike, and refuses a second one with the
file and line 1 instead of letting it garble the first field (a ``.tpp`` file's ``NAME`` line
was silently ignored, its name taken from the file's stem).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import sh_opt
from sh_opt import FormatError, generate, read, write
from sh_opt.cli import main
from sh_opt.tpp import read_tpp

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
MARK = b"\xef\xbb\xbf"


def _seed(suffix: str, tmp_path: Path) -> bytes:
    if suffix == ".graphml":
        write(generate(5, 2, seed=3), tmp_path / "seed.graphml")
        return (tmp_path / "seed.graphml").read_bytes()
    return {
        ".json": REPO / "instances" / "paper" / "lab_incomplete.json",
        ".dat": DATA / "tiny.dat",
        ".exp.dat": DATA / "tiny_exp.dat",
        ".tpp": DATA / "tpp" / "tiny_cap.tpp",
    }[suffix].read_bytes()


def _put(folder: Path, suffix: str, data: bytes) -> Path:
    folder.mkdir(exist_ok=True)
    path = folder / f"x{suffix.removeprefix('.exp')}"  # the same stem: names compare equal
    path.write_bytes(data)
    return path


SUFFIXES = [".json", ".dat", ".exp.dat", ".tpp", ".graphml"]


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_one_leading_mark_reads_as_the_file_without_it(suffix, tmp_path):
    """Same instance, name included, as the plain file."""
    data = _seed(suffix, tmp_path)
    assert not data.startswith(MARK)
    plain = read(_put(tmp_path / "plain", suffix, data))
    marked = read(_put(tmp_path / "bom", suffix, MARK + data))
    assert marked == plain
    assert marked.name == plain.name


def test_a_marked_tpp_file_keeps_its_name_line(tmp_path):
    """The first line of the file is ``NAME:tiny_cap``: behind one mark it is still read."""
    data = (DATA / "tpp" / "tiny_cap.tpp").read_bytes()
    assert data.startswith(b"NAME:tiny_cap")
    assert read_tpp(_put(tmp_path, ".tpp", MARK + data)).name == "tiny_cap"


@pytest.mark.parametrize("suffix", SUFFIXES)
def test_a_second_mark_is_refused_with_the_file_and_line_one(suffix, tmp_path):
    path = _put(tmp_path, suffix, MARK * 2 + _seed(suffix, tmp_path))
    with pytest.raises(FormatError) as exc:
        read(path)
    assert str(exc.value) == (f"{path}:1: a second byte-order mark (U+FEFF) at offset 3: one "
                              "leading mark is dropped, a repeated one is not")
    assert (exc.value.path, exc.value.line) == (str(path), 1)


def test_a_second_mark_is_refused_by_read_tpp_too(tmp_path):
    path = _put(tmp_path, ".tpp", MARK * 2 + (DATA / "tpp" / "tiny_cap.tpp").read_bytes())
    with pytest.raises(FormatError, match=r":1: a second byte-order mark"):
        read_tpp(path)


def test_the_cli_says_so_in_one_line_and_exits_2(tmp_path, capsys):
    """``info``: the one stderr line; ``validate``: its verdict line on stdout, exit 2."""
    path = _put(tmp_path, ".json", MARK * 2 + _seed(".json", tmp_path))
    why = f"{path}:1: a second byte-order mark (U+FEFF) at offset 3: one leading mark is " \
          "dropped, a repeated one is not"
    assert main(["info", str(path)]) == 2
    out, err = capsys.readouterr()
    assert (out, err) == ("", f"sh-opt: error: {why}\n")
    assert main(["validate", str(path)]) == 2
    assert capsys.readouterr().out == f"{why}\n"


def test_python_json_refuses_what_the_reader_accepts(tmp_path):
    """The leniency is ours, on purpose: ``json.loads`` refuses the decoded text."""
    data = MARK + _seed(".json", tmp_path)
    with pytest.raises(json.JSONDecodeError, match="BOM"):
        json.loads(data.decode("utf-8"))
    assert read(_put(tmp_path, ".json", data)).name == "lab_incomplete"


@pytest.mark.parametrize("fmt", ["json", "dat", "dat-exp", "graphml"])
def test_the_writers_never_write_a_mark(fmt, tmp_path):
    out = tmp_path / ("x.graphml" if fmt == "graphml" else f"x.{fmt.split('-')[0]}")
    write(sh_opt.generate(4, 1, seed=1), out, fmt)
    assert not out.read_bytes().startswith(MARK)
