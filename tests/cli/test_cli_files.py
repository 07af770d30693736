"""The file commands of ``sh-opt``: validate, info, generate, convert."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sh_opt import generate, read
from sh_opt.cli import main
from sh_opt.formats.json_format import dumps

DATA = Path(__file__).parents[1] / "data"
PAPER = Path(__file__).resolve().parents[2] / "instances" / "paper"
BAD_DAT = "[map]\na* b 2\n[distr]\nm b 0.5 a 0.4\n"


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("sh-opt: error: ")
    return lines[0]


def test_validate_prints_ok_for_each_good_file(capsys):
    """Exit 0 and one 'OK' line per file, with its size."""
    files = [str(DATA / "tiny.dat"), str(PAPER / "lab.json")]
    assert main(["validate", *files]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out == [f"{files[0]}: OK (4 nodes, 2 objects, edges costs)",
                   f"{files[1]}: OK (8 nodes, 4 objects, matrix costs)"]


def test_validate_checks_every_file_and_exits_2_if_any_is_bad(tmp_path, capsys):
    """A bad file, a missing one and a good one after them: three lines, exit 2; the bad line
    names file, line, object and value."""
    bad = tmp_path / "bad.dat"
    bad.write_text(BAD_DAT)
    missing = tmp_path / "none.json"
    good = DATA / "tiny.dat"
    assert main(["validate", str(bad), str(missing), str(good)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{bad}:4: object 'm': probabilities sum to 0.9, expected 1"
    assert out[1] == f"{missing}: no such file"
    assert out[2].startswith(f"{good}: OK")


def test_info_describes_the_incomplete_lab(capsys):
    """Nodes, start, cost kind, metric or not, priors, support, arrangement counts."""
    assert main(["info", str(PAPER / "lab_incomplete.json")]) == 0
    out = capsys.readouterr().out
    assert "nodes        8: kitchen gc_1 gc_2 gc_middle gc_0 whiteboard gc_3 fc" in out
    assert "start        fc" in out
    assert "costs        edges" in out
    assert "metric map   no" in out
    assert "  ball         gc_middle 0.5, kitchen 0.5" in out
    assert "support      7 nodes" in out
    assert "arrangements 72 possible, 10 stored (Exp0," in out  # 2 * 4 * 3 * 3 = 72


def test_info_json_gives_the_same_facts(capsys):
    """--json prints a JSON object with the priors and counts."""
    assert main(["info", str(DATA / "tiny.dat"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["start"] == "s" and s["cost_kind"] == "edges" and s["metric_map"] is False
    assert s["objects"][0]["prior"] == [{"nodes": ["a"], "p": 0.25},
                                        {"nodes": ["b", "c"], "p": 0.75}]
    assert s["support"] == ["a", "b", "c"]
    assert (s["n_arrangements"], s["stored_arrangements"]) == (2, ["arr"])


def test_generate_writes_the_same_bytes_as_the_library(tmp_path, capsys):
    """--out twice gives identical files, equal to sh_opt.generate; stdout gives the same."""
    args = ["generate", "--nodes", "6", "--objects", "3", "--seed", "5"]
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main([*args, "--out", str(a)]) == 0
    assert main([*args, "--out", str(b)]) == 0
    expected = dumps(generate(6, 3, seed=5))
    assert a.read_text() == b.read_text() == expected
    capsys.readouterr()
    assert main(args) == 0
    assert capsys.readouterr().out == expected


def test_generate_passes_every_option(tmp_path):
    """The options reach generate(): a .dat file with the asked rules."""
    out = tmp_path / "g.dat"
    assert main(["generate", "--nodes", "19", "--objects", "6", "--min-locations", "3",
                 "--max-locations", "3", "--alpha", "2", "--square", "10", "--exclude-start",
                 "--disjoint", "--seed", "1", "--name", "h", "--out", str(out)]) == 0
    inst = read(out)
    assert inst == generate(19, 6, 3, 3, 2.0, 10.0, 1, "h", exclude_start=True, disjoint=True)


def test_generate_bad_parameter_exits_2_and_writes_nothing(tmp_path, capsys):
    """An impossible request: one stderr line, exit 2, no file."""
    out = tmp_path / "g.json"
    assert main(["generate", "--nodes", "2", "--seed", "0", "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "--max-locations 3 needs 3 distinct nodes, but only 2" in line
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args", [["--out", "g.tpp"], ["--format", "tpplib"]])
def test_generate_to_a_read_only_format_names_it_and_the_writable_ones(tmp_path, capsys, args):
    """A .tpp output (read-only format): one stderr line naming it, exit 2, no file."""
    args = [str(tmp_path / a) if a.endswith(".tpp") else a for a in args]
    assert main(["generate", "--nodes", "3", *args]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "format 'tpplib' cannot be written; writable formats: dat, dat-exp, json" in line
    assert list(tmp_path.iterdir()) == []


def test_convert_round_trips_dat_json_dat(tmp_path):
    """dat -> json -> dat-exp -> json keeps the instance."""
    j, d, j2 = tmp_path / "t.json", tmp_path / "t.dat", tmp_path / "t2.json"
    assert main(["convert", str(DATA / "tiny.dat"), str(j)]) == 0
    assert main(["convert", str(j), str(d), "--to", "dat-exp"]) == 0
    assert "[obj]" in d.read_text()
    assert main(["convert", str(d), str(j2), "--from", "dat"]) == 0
    assert read(j2) == read(j) == read(DATA / "tiny.dat")


def test_convert_refusal_leaves_no_file(tmp_path, capsys):
    """Ten arrangements cannot go to .dat: exit 2, the message names OUT, nothing written."""
    out = tmp_path / "lab.dat"
    assert main(["convert", str(PAPER / "lab_incomplete.json"), str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert f"{out}: instance has 10 arrangements" in line
    assert list(tmp_path.iterdir()) == []


def test_convert_bad_input_keeps_an_existing_output(tmp_path, capsys):
    """A bad IN: exit 2 with file:line, and an OUT that was there keeps its old content."""
    bad = tmp_path / "bad.dat"
    bad.write_text(BAD_DAT)
    out = tmp_path / "out.json"
    out.write_text("old")
    assert main(["convert", str(bad), str(out)]) == 2
    assert f"{bad}:4: object 'm'" in _one_error_line(capsys.readouterr().err)
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.dat", "out.json"]


@pytest.mark.parametrize(
    ("extra", "fragment"),
    [(["--to", "xml"], "unknown format 'xml'; known formats: dat, dat-exp, json"),
     ([], "cannot tell the format from the extension")],
)
def test_convert_unknown_output_format_fails_before_reading(tmp_path, capsys, extra, fragment):
    """An unknown --to or extension is reported (with the known ones) and nothing is made."""
    out = tmp_path / "out.xyz"
    assert main(["convert", str(tmp_path / "missing.dat"), str(out), *extra]) == 2
    assert fragment in _one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_cli_process_exits_2_without_traceback(tmp_path):
    """The installed entry point, as a user runs it: exit code 2, one stderr line."""
    bad = tmp_path / "bad.dat"
    bad.write_bytes(b"[map]\na* b 2\n[distr]\nm b \xff\n")
    proc = subprocess.run([sys.executable, "-m", "sh_opt", "convert", str(bad),
                           str(tmp_path / "o.json")], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    line = _one_error_line(proc.stderr)
    assert f"{bad}:4: byte 0xff at offset" in line
    assert not (tmp_path / "o.json").exists()


# ---------------------------------------------------------------------- validate / info agree
TPP = DATA / "tpp" / "tiny.tpp"


def test_validate_and_info_agree_on_a_tpp_file(capsys):
    """validate checks the hunt that info describes (the default conversion), not the TPP."""
    assert main(["validate", str(TPP)]) == 0
    line = capsys.readouterr().out.strip()
    assert line == (f"{TPP}: OK (4 nodes, 2 objects, matrix costs; a tpplib file, checked as "
                    "its default conversion to a hunt)")
    assert main(["info", str(TPP), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["nodes"]) == 4 and len(info["objects"]) == 2
    assert info["cost_kind"] == "matrix" and info["name"] == read(TPP).name


def test_validate_json_gives_one_object_per_file(tmp_path, capsys):
    """--json: one JSON line per file, ok or the error; exit 2 if any is bad."""
    good, bad = DATA / "tiny.dat", tmp_path / "bad.dat"
    bad.write_text(BAD_DAT)
    assert main(["validate", "--json", str(good), str(bad), str(TPP)]) == 2
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert rows[0] == {"path": str(good), "ok": True, "format": "dat", "name": "tiny",
                       "n_nodes": 4, "n_objects": 2, "cost_kind": "edges",
                       "converted_from": None}
    assert rows[1]["ok"] is False and rows[1]["error"].startswith(f"{bad}:4: object 'm'")
    assert rows[2]["ok"] is True and rows[2]["converted_from"] == "tpplib"


# ---------------------------------------------------------------------- generate suites
def test_generate_count_into_a_folder_gives_consecutive_seeds(tmp_path, capsys):
    """--count 3 --seed 5 --out DIR/: three files, seeds 5, 6, 7, each equal to generate()."""
    out = tmp_path / "suite"
    assert main(["generate", "--nodes", "5", "--count", "3", "--seed", "5", "--out",
                 f"{out}/", "--json"]) == 0
    rows = [json.loads(x) for x in capsys.readouterr().out.splitlines()]
    assert [r["seed"] for r in rows] == [5, 6, 7]
    for r in rows:
        assert r["path"] == str(out / f"gen-n5-k4-s{r['seed']}.json")
        assert read(r["path"]) == generate(5, seed=r["seed"])
    assert sorted(p.name for p in out.iterdir()) == [f"gen-n5-k4-s{s}.json" for s in (5, 6, 7)]


def test_generate_count_with_a_pattern_and_a_name(tmp_path):
    """--out 'g-{i}.dat' and --name 'h{seed}': files g-0.dat, g-1.dat named h2, h3."""
    assert main(["generate", "--nodes", "4", "--count", "2", "--seed", "2", "--name",
                 "h{seed}", "--out", str(tmp_path / "g-{i}.dat")]) == 0
    assert read(tmp_path / "g-0.dat") == generate(4, seed=2, name="h2")
    assert read(tmp_path / "g-1.dat") == generate(4, seed=3, name="h3")


def test_generate_count_with_a_pattern_creates_its_folder(tmp_path, monkeypatch):
    """The README's `--out 'suite/g-{seed}.json'` in a fresh folder: `suite/` is created, as
    it is for `--out suite/` (it used to fail: "no folder 'suite'")."""
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "--nodes", "4", "--count", "2", "--seed", "0", "--out",
                 "suite/g-{seed}.json"]) == 0
    assert sorted(p.name for p in (tmp_path / "suite").iterdir()) == ["g-0.json", "g-1.json"]
    assert read(tmp_path / "suite" / "g-1.json") == generate(4, seed=1)


def test_generate_count_with_a_bad_pattern_creates_no_folder(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["generate", "--nodes", "4", "--count", "2", "--out", "s/g-{i}-{j}.json"]) == 2
    assert "bad --out pattern" in _one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "fragment"), [
    (["--count", "2", "--out", "one.json"], "--count 2 needs --out to be a folder"),
    (["--count", "2"], "--count 2 needs --out"),
    (["--count", "2", "--name", "same", "--out", "{i}.json"], None),
    (["--count", "0", "--out", "x/"], "--count must be at least 1"),
    (["--json"], "--json needs --out"),
    (["--count", "2", "--out", "g-{i}-{j}.json"], "bad --out pattern"),
])
def test_generate_count_misuse_exits_2_and_writes_nothing(tmp_path, capsys, monkeypatch,
                                                         args, fragment):
    monkeypatch.chdir(tmp_path)
    code = main(["generate", "--nodes", "4", *args])
    if fragment is None:  # a fixed name gets -s<seed> appended: distinct names, two files
        assert code == 0
        assert read(tmp_path / "0.json").name == "same-s0"
        assert read(tmp_path / "1.json").name == "same-s1"
        return
    assert code == 2
    assert fragment in _one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


def test_generate_a_billion_nodes_is_refused_at_once(tmp_path, capsys):
    """--nodes 1000000000: exit 2 in well under a second, no file, one line."""
    import time

    t0 = time.perf_counter()
    assert main(["generate", "--nodes", "1000000000", "--out", str(tmp_path / "g.json")]) == 2
    assert time.perf_counter() - t0 < 1.0
    assert "--nodes must be at most 5000" in _one_error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("args", "line"), [
    (["--nodes", "0"], "--nodes must be at least 1, got 0"),
    (["--nodes", "5", "--objects", "0"], "--objects must be at least 1, got 0"),
    (["--nodes", "5", "--min-locations", "3", "--max-locations", "2"],
     "--min-locations (3) exceeds --max-locations (2)"),
    (["--nodes", "5", "--alpha", "-1"], "--alpha must be positive and finite, got -1.0"),
    (["--nodes", "5", "--seed", "-2"], "--seed must be at least 0, got -2"),
])
def test_generate_names_its_flags_in_a_refusal(tmp_path, capsys, monkeypatch, args, line):
    """The command line says `--nodes`, not the library's `n_nodes`; one line, no file."""
    monkeypatch.chdir(tmp_path)
    assert main(["generate", *args, "--out", "g.json"]) == 2
    assert _one_error_line(capsys.readouterr().err).startswith(f"sh-opt: error: {line}")
    assert list(tmp_path.iterdir()) == []


def test_generate_one_file_with_braces_in_its_name_is_taken_literally(tmp_path):
    assert main(["generate", "--nodes", "3", "--out", str(tmp_path / "a{b}.json")]) == 0
    assert read(tmp_path / "a{b}.json") == generate(3)


def test_convert_json_describes_what_was_written(tmp_path, capsys):
    out = tmp_path / "t.graphml"
    assert main(["convert", str(DATA / "tiny.dat"), str(out), "--json"]) == 0
    row = json.loads(capsys.readouterr().out)
    assert row == {"input": str(DATA / "tiny.dat"), "output": str(out), "from": "dat",
                   "to": "graphml", "name": "tiny", "n_nodes": 4, "n_objects": 2,
                   "cost_kind": "edges"}
    assert read(out) == read(DATA / "tiny.dat")


@pytest.mark.parametrize("option", [["--beta", "2"], ["--rule", "uniform"], ["--markets", "0"],
                                    ["--products", "1"], ["--seed", "3"]])
def test_convert_refuses_tpp_options_on_a_hunt_file(tmp_path, capsys, option):
    """`convert lab.json out.json --beta 2`: the option would be ignored without a word (it
    applies to .tpp input only); now exit 2, one line naming the file and option, no file."""
    out = tmp_path / "out.json"
    assert main(["convert", str(PAPER / "lab.json"), str(out), *option]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith(f"sh-opt: error: {PAPER / 'lab.json'}: {option[0]} ")
    assert "TPPLIB (.tpp) input" in line
    assert not out.exists()
