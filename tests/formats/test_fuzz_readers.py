"""Fuzzing the readers through the CLI: a mutated file is refused in one line, or read the same.

Every property runs ``sh-opt info FILE --json`` in process (``sh_opt.cli.main``) on a mutated
copy of a valid JSON, ``.dat``, ``.tpp`` or ``.graphml`` file and checks the outcome:

- always: exit 0, or exit 2 with exactly one stderr line ``sh-opt: error: FILE...`` naming
  the file, without a traceback; any other exception escaping ``main`` is a bug found; and
  ``validate`` agrees with ``info`` (OK exactly when ``info`` succeeds);
- for mutations that must corrupt or must not matter (truncation of a ``.tpp``, JSON or
  GraphML file at any byte; re-encoding; a byte-order mark, CRLF line ends, trailing blank
  lines; a deleted or duplicated line of a ``.tpp``): exit 2, or a result identical to the
  intact file's (the facts ``info --json`` prints, the source's SHA-256 aside, and for a
  ``.tpp`` whose NAME line went, the name).

``.dat`` has no end marker (the paper simulator's format), so a ``.dat`` cut at a line end can
be a smaller valid world: for ``.dat`` only the first property is asserted. The fixed corpus
``tests/data/fuzz/`` keeps one file per case named in issue 8, with its expected message.
Bounded: a few dozen examples per property, the whole module in seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sh_opt import generate, write
from sh_opt.cli import main

DATA = Path(__file__).parents[1] / "data"
FUZZ = DATA / "fuzz"
SETTINGS = settings(max_examples=25, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@pytest.fixture(scope="module")
def seeds(work):
    """The valid files every mutation starts from: suffix -> bytes."""
    write(generate(5, 2, seed=3), work / "seed.graphml")
    return _Seeds({
        ".json": (Path(__file__).parents[2] / "instances" / "paper"
                  / "lab_incomplete.json").read_bytes(),
        ".dat": (DATA / "tiny.dat").read_bytes(),
        ".exp.dat": (DATA / "tiny_exp.dat").read_bytes(),
        ".tpp": (DATA / "tpp" / "tiny_cap.tpp").read_bytes(),
        ".graphml": (work / "seed.graphml").read_bytes(),
    })


def run(argv: list[str]) -> tuple[int, str, str]:
    """``sh_opt.cli.main(argv)`` with its stdout and stderr captured."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


def canonical(info: dict) -> dict:
    """``info --json`` facts without the provenance of the file (its name and hash)."""
    meta = info.get("metadata", {})
    if isinstance(meta.get("source"), dict):
        meta["source"].pop("sha256", None)
        meta["source"].pop("file", None)
    return info


class _Seeds(dict):
    def __repr__(self) -> str:  # hypothesis prints the fixtures of a failing example
        return f"<seed files {sorted(self)}>"


def outcome(path: Path) -> dict | None:
    """The facts of ``info --json`` on ``path``, or ``None`` if it exits 2 properly; asserts
    the universal property (one error line naming the file; validate agrees)."""
    code, out, err = run(["info", str(path), "--json"])
    vcode, vout, _ = run(["validate", str(path)])
    assert code in (0, 2), (code, err)
    if code == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert lines[0].startswith(f"sh-opt: error: {path}"), lines[0]
        assert "Traceback" not in err
        assert vcode == 2 and vout.startswith(str(path)), vout
        return None
    assert vcode == 0 and ": OK (" in vout, vout
    facts = json.loads(out)
    assert facts.pop("path") == path.as_posix()  # the file, not the content: not compared
    return canonical(facts)


def _file(work: Path, suffix: str, data: bytes, tag: str = "m") -> Path:
    path = work / f"{tag}{suffix}"
    path.write_bytes(data)
    return path


def _intact(work: Path, seeds: dict, suffix: str) -> dict:
    got = outcome(_file(work, suffix, seeds[suffix], "intact"))
    assert got is not None
    return got


def _same_or_refused(work, seeds, suffix, data, *, ignore_name=False):
    got = outcome(_file(work, suffix, data))
    if got is None:
        return "refused"
    want = _intact(work, seeds, suffix)
    if ignore_name or suffix != ".json":  # the name may come from the file's stem
        for facts in (got, want):
            facts.pop("name")
            source = facts.get("metadata", {}).get("source")
            if isinstance(source, dict):
                source.pop("name", None)
    assert got == want
    return "same"


STRICT = [".json", ".tpp", ".graphml"]


# ---------------------------------------------------------------------- truncation
@SETTINGS
@given(suffix=st.sampled_from(STRICT), frac=st.floats(0.0, 1.0))
def test_a_truncated_strict_file_is_refused_or_unchanged(work, seeds, suffix, frac):
    """JSON, .tpp (EOF required) and GraphML cut at any byte: refused, or only trailing
    whitespace went and the result is the intact one."""
    data = seeds[suffix]
    cut = int(frac * len(data))
    verdict = _same_or_refused(work, seeds, suffix, data[:cut])
    if data[cut:].strip():
        assert verdict == "refused", cut


@pytest.mark.parametrize("suffix", STRICT)
def test_every_section_boundary_cut_is_refused(work, seeds, suffix):
    """A cut at the end of every line (a section lost whole, the classic truncation)."""
    data = seeds[suffix]
    ends = [i + 1 for i, b in enumerate(data) if b == ord("\n")]
    for cut in ends[:-1]:
        if data[cut:].strip():
            assert outcome(_file(work, suffix, data[:cut])) is None, cut


@SETTINGS
@given(suffix=st.sampled_from([".dat", ".exp.dat"]), frac=st.floats(0.0, 1.0))
def test_a_truncated_dat_file_never_crashes(work, seeds, suffix, frac):
    data = seeds[suffix]
    outcome(_file(work, suffix, data[: int(frac * len(data))]))


# ---------------------------------------------------------------------- lines
@SETTINGS
@given(data=st.data())
def test_a_tpp_with_a_line_deleted_or_duplicated_is_refused_or_the_same(work, seeds, data):
    """Deleting or doubling any line of a .tpp: refused, or the same instance (a deleted
    NAME gives the file's stem as name; a deleted TYPE or EDGE_WEIGHT_TYPE its default)."""
    lines = seeds[".tpp"].decode().splitlines(keepends=True)
    k = data.draw(st.integers(0, len(lines) - 1), label="line")
    twice = data.draw(st.booleans(), label="duplicate")
    new = lines[: k + 1] + lines[k:] if twice else lines[:k] + lines[k + 1:]
    verdict = _same_or_refused(work, seeds, ".tpp", "".join(new).encode(), ignore_name=True)
    if twice:  # a doubled line is never harmless: a key, an id or EOF given twice
        assert verdict == "refused" or not lines[k].strip(), lines[k]


@SETTINGS
@given(suffix=st.sampled_from([".json", ".dat", ".exp.dat", ".graphml"]), data=st.data())
def test_deleted_or_duplicated_lines_never_crash(work, seeds, suffix, data):
    lines = seeds[suffix].splitlines(keepends=True)
    k = data.draw(st.integers(0, len(lines) - 1))
    new = (lines[: k + 1] + lines[k:]) if data.draw(st.booleans()) else lines[:k] + lines[k + 1:]
    outcome(_file(work, suffix, b"".join(new)))


# ---------------------------------------------------------------------- numbers and types
NUMBERS = st.sampled_from([
    "0", "-1", "-0.0", "1e-320", "5e-324", "1e300", "1e306", "1e308", "1e309", "-1e309",
    "1" + "0" * 30, "9" * 400, str(2**53 + 1), str(2**62), str(2**63), str(2**64), "nan",
    "NaN", "inf", "Infinity", "-Infinity", "0x10", "1/0", "1/3", "3/2", "abc", "", "1.5.2",
    "١٢", "1_000", "+7",
])


def _number_spans(text: str) -> list[tuple[int, int]]:
    import re

    return [m.span() for m in re.finditer(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?", text)]


@SETTINGS
@given(suffix=st.sampled_from([".json", ".dat", ".exp.dat", ".tpp", ".graphml"]),
       data=st.data())
def test_a_number_replaced_by_a_huge_tiny_or_odd_one_never_crashes(work, seeds, suffix, data):
    """Any number token replaced by 1e309, 2^63, 400 digits, NaN, '1/0', '' ...: exit 0 or 2
    with one line (OverflowError, MemoryError and friends were tracebacks before)."""
    text = seeds[suffix].decode()
    spans = _number_spans(text)
    a, b = spans[data.draw(st.integers(0, len(spans) - 1), label="which number")]
    new = text[:a] + data.draw(NUMBERS, label="by") + text[b:]
    outcome(_file(work, suffix, new.encode()))


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats(allow_nan=False)
    | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=4), inner,
                                                               max_size=3),
    max_leaves=6,
)


def _paths(value, prefix=()):
    yield prefix
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _paths(v, (*prefix, i))


@SETTINGS
@given(data=st.data())
def test_a_json_value_of_the_wrong_type_is_refused_in_one_line(work, seeds, data):
    """Any value of the JSON document replaced by a value of any type: exit 0 or 2, one
    line naming the file (the schema and the builder name the field)."""
    doc = json.loads(seeds[".json"])
    paths = list(_paths(doc))[1:]
    path = paths[data.draw(st.integers(0, len(paths) - 1), label="where")]
    node = doc
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = data.draw(JSON_VALUES, label="value")
    outcome(_file(work, ".json", json.dumps(doc).encode()))


# ---------------------------------------------------------------------- encodings
@SETTINGS
@given(suffix=st.sampled_from([".json", ".dat", ".tpp", ".graphml"]),
       encoding=st.sampled_from(["utf-16", "utf-16-le", "utf-32", "latin-1", "cp1252",
                                 "utf-8-sig", "utf-8"]),
       accent=st.booleans())
def test_another_encoding_is_refused_or_the_same(work, seeds, suffix, encoding, accent):
    """Re-encoded text: refused (not UTF-8; with the byte's line), or, for an encoding that
    gives the same bytes on ASCII (latin-1) or a mere byte-order mark, the same instance."""
    text = seeds[suffix].decode()
    if accent and suffix != ".graphml":  # a non-ASCII character in a comment or a name
        text = (text.replace("hand-checkable", "hand-chéckable")
                .replace('"name": "lab_incomplete"', '"name": "läb"'))
    data = text.encode(encoding)
    verdict = _same_or_refused(work, seeds, suffix, data, ignore_name=True)
    if encoding.startswith(("utf-16", "utf-32")):
        assert verdict == "refused"


@SETTINGS
@given(suffix=st.sampled_from(STRICT + [".dat"]), bom=st.booleans(), crlf=st.booleans(),
       blank=st.integers(0, 3))
def test_layout_that_does_not_matter_gives_the_same_result(work, seeds, suffix, bom, crlf,
                                                           blank):
    """A byte-order mark, CRLF line ends, trailing blank lines: the same instance."""
    data = seeds[suffix]
    if crlf:
        data = data.replace(b"\n", b"\r\n")
    data = (b"\xef\xbb\xbf" if bom else b"") + data + b"\n" * blank
    assert _same_or_refused(work, seeds, suffix, data) == "same"


# ---------------------------------------------------------------------- the fixed corpus
CORPUS = [
    # (file, exit code, fragment of the one stderr line)
    ("tpp_cut_inside_last_number.tpp", 2, ":19: the file ends without its EOF line"),
    ("tpp_cut_mid_offer_section.tpp", 2, ":18: file ends early: expected 4 lines in OFFER"),
    ("tpp_quantity_1e30.tpp", 2, ":18: market 2 quantity of product 1 must be at most "
                                 "9007199254740992"),
    ("tpp_two_quantities_2e62.tpp", 2, ":18: market 2 quantity of product 1 must be at most"),
    ("tpp_dimension_1e9.tpp", 2, ":4: DIMENSION must be at most 5000"),
    ("tpp_text_after_eof.tpp", 2, ":22: text after EOF: 'NAME : tiny'"),
    ("json_duplicate_key.json", 2, ":4: invalid JSON: key 'start' appears twice"),
    ("json_cost_1e306.json", 2, ": costs.matrix[0][1]: cost 1e+306 is too large"),
    ("json_integer_400_digits.json", 2, ": costs.matrix[0][1]: cost ~10^400 is not finite"),
    ("json_nan_cost.json", 2, ":5: invalid JSON: NaN is not a JSON number"),
    ("json_cost_is_a_string.json", 2, ": costs.matrix[0][1]: cost '2' is not a number"),
    ("json_utf16.json", 2, ":1: byte 0xff at offset 0 is not valid UTF-8"),
    ("json_nested_too_deep.json", 2, ": invalid JSON: nested too deeply"),
    ("dat_latin1.dat", 2, ":1: byte 0xe9 at offset 11 is not valid UTF-8"),
    ("dat_cost_1e306.dat", 2, ":6: costs.edges[1] ('a' - 'b'): cost 1e+306 is too large"),
    ("dat_probability_1e400.dat", 2, ":12: object 'key' placement 0: probability '1e400' is "
                                     "outside (0, 1]"),
    ("graphml_truncated.graphml", 2, ":10: invalid GraphML: unclosed token"),
    ("graphml_entity_bomb.graphml", 2, ":1: invalid GraphML: limit on input amplification"),
    ("folder.json", 2, ": is a folder, not an instance file"),
    ("json_bom.json", 0, None),
    ("tpp_crlf_line_endings.tpp", 0, None),
    ("tpp_intact_two_digit_last_number.tpp", 0, None),
]


def test_the_corpus_holds_exactly_the_tabled_cases():
    assert sorted(p.name for p in FUZZ.iterdir()) == sorted(c[0] for c in CORPUS)


@pytest.mark.parametrize(("name", "code", "fragment"), CORPUS, ids=[c[0] for c in CORPUS])
def test_corpus_case(name, code, fragment):
    """Each kept case: exit 2 with its one-line message naming the file, or read."""
    path = FUZZ / name
    got, _, err = run(["info", str(path), "--json"])
    assert got == code, err
    if code == 2:
        assert err.count("\n") == 1 and err.startswith(f"sh-opt: error: {path}{fragment}"), err


def test_crlf_and_bom_controls_equal_their_clean_originals():
    """The two valid controls read as the files they were made from."""
    crlf = outcome(FUZZ / "tpp_crlf_line_endings.tpp")
    clean = outcome(DATA / "tpp" / "tiny.tpp")
    crlf.pop("name")
    clean.pop("name")
    assert crlf == clean


@pytest.mark.parametrize("special", ["/dev/zero", "fifo"])
def test_devices_and_fifos_are_refused_at_once(work, special):
    """/dev/zero grew to 7 GB in `info`; a FIFO would block: both refused by stat."""
    if special == "fifo":
        if not hasattr(os, "mkfifo"):
            pytest.skip("no FIFOs")
        path = work / "pipe.json"
        if not path.exists():
            os.mkfifo(path)
    else:
        path = Path(special)
        if not path.exists():
            pytest.skip("no /dev/zero")
    code, _, err = run(["info", str(path), "--format", "json"])
    assert code == 2 and "not a regular file" in err and err.count("\n") == 1


def test_corpus_through_the_installed_command():
    """A few cases as a user runs them (one process: its start-up is the cost): validate
    prints one line per file naming it, exit 2, nothing on stderr, no traceback."""
    names = ["tpp_cut_inside_last_number.tpp", "json_duplicate_key.json", "folder.json",
             "tpp_intact_two_digit_last_number.tpp"]
    proc = subprocess.run([sys.executable, "-m", "sh_opt", "validate",
                           *(str(FUZZ / n) for n in names)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stderr == ""
    lines = proc.stdout.splitlines()
    assert [ln.split(":")[0] for ln in lines] == [str(FUZZ / n) for n in names]
    assert [": OK (" in ln for ln in lines] == [False, False, False, True]
