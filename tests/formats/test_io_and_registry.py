"""Small contracts: atomic writes name the user's path, write() refuses non-hunts, and the
registry refuses settings given with a policy object."""

from __future__ import annotations

import pytest

import sh_opt
import sh_opt.cli
from sh_opt._io import atomic_write
from sh_opt.errors import FormatError


def test_atomic_write_to_a_missing_folder_names_the_target_not_a_temporary_file(tmp_path):
    """The error names the path the user gave (no hidden .tmp name), and nothing is left."""
    target = tmp_path / "nodir" / "out.json"
    with pytest.raises(FileNotFoundError, match=r"out\.json.*no folder"):
        atomic_write(target, "x")
    with pytest.raises(IsADirectoryError, match="it is a folder"):
        atomic_write(tmp_path, "x")
    assert list(tmp_path.iterdir()) == []


def test_cli_convert_into_a_missing_folder_is_one_line_naming_out(tmp_path, capsys):
    """`sh-opt convert IN OUT` with OUT in a missing folder: exit 2, OUT named."""
    inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"1": 1.0}})
    sh_opt.write(inst, tmp_path / "in.json")
    out = tmp_path / "nodir" / "out.json"
    assert sh_opt.cli.main(["convert", str(tmp_path / "in.json"), str(out)]) == 2
    err = capsys.readouterr().err
    assert "out.json" in err and ".tmp" not in err


def test_write_refuses_what_is_not_a_hunt_instance(tmp_path):
    """Writing a TPP instance (or anything else) names the type; no file appears."""
    with pytest.raises(FormatError, match="only a scavenger-hunt Instance can be written, "
                                          "got a dict"):
        sh_opt.write({"nodes": []}, tmp_path / "x.json")
    assert not (tmp_path / "x.json").exists()


def test_get_with_a_policy_object_and_settings_is_refused():
    """Settings would be silently ignored with an object: they raise instead."""
    pol = sh_opt.policies.get("salesman")
    assert sh_opt.policies.get(pol) is pol
    with pytest.raises(ValueError, match=r"settings \['solution_limit'\] given with a policy"):
        sh_opt.policies.get(pol, solution_limit=5)


# ---------------------------------------------------------------------- bounded reads
import os  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from sh_opt._io import DEFAULT_MAX_READ_BYTES, max_read_bytes, read_bytes  # noqa: E402

TINY = Path(__file__).parents[1] / "data" / "tiny.dat"


def _refused_fast(path, fragment, **kw):
    t0 = time.perf_counter()
    with pytest.raises(FormatError, match=fragment) as info:
        sh_opt.read(path, **kw)
    assert time.perf_counter() - t0 < 2.0
    assert info.value.path == str(path) and str(path) in str(info.value)
    return info.value


def test_a_missing_file_says_no_such_file_with_its_path(tmp_path):
    """Not an OSError text from deep inside: 'PATH: no such file'."""
    err = _refused_fast(tmp_path / "none.json", "no such file")
    assert str(err) == f"{tmp_path / 'none.json'}: no such file"
    _refused_fast(tmp_path / "none" / "x.json", "no such file")


def test_a_folder_is_refused_as_a_folder(tmp_path):
    folder = tmp_path / "suite.json"
    folder.mkdir()
    _refused_fast(folder, "is a folder, not an instance file")


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_dev_zero_is_refused_at_once_without_reading():
    """/dev/zero (an endless character device) is refused by stat, before any read."""
    _refused_fast("/dev/zero", "is a character device, not a regular file", fmt="json")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs on this system")
def test_a_fifo_is_refused_without_blocking(tmp_path):
    """A named pipe nobody writes to would block open() and read(): refused by stat."""
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    _refused_fast(fifo, r"is a FIFO \(named pipe\), not a regular file")


def test_a_file_over_the_read_limit_is_refused_with_its_size_and_the_override(tmp_path,
                                                                               monkeypatch):
    """max_bytes= and $SH_OPT_MAX_READ_MB set the limit; the message says how to raise it."""
    size = TINY.stat().st_size
    err = _refused_fast(TINY, f"the file has {size} bytes", max_bytes=size - 1)
    assert "max_bytes=" in str(err) and "SH_OPT_MAX_READ_MB" in str(err)
    assert sh_opt.read(TINY, max_bytes=size).n_nodes == 4
    assert max_read_bytes() == DEFAULT_MAX_READ_BYTES == 256 * 2**20
    monkeypatch.setenv("SH_OPT_MAX_READ_MB", "0.0001")  # 104 bytes
    _refused_fast(TINY, "263 bytes .* more than the read limit of 9.918e-05 MiB")
    monkeypatch.setenv("SH_OPT_MAX_READ_MB", "lots")
    with pytest.raises(FormatError, match="SH_OPT_MAX_READ_MB='lots' is not a positive number"):
        read_bytes(TINY)


def test_tpp_reader_reads_bounded_too(tmp_path):
    """read_tpp goes through the same bounded read (a folder, /dev/zero)."""
    from sh_opt.tpp import read_tpp

    with pytest.raises(FormatError, match="is a folder"):
        read_tpp(tmp_path)
    if Path("/dev/zero").exists():
        with pytest.raises(FormatError, match="character device"):
            read_tpp("/dev/zero")


@pytest.mark.parametrize("command", ["validate", "info"])
def test_cli_on_a_folder_and_a_missing_file_says_so(tmp_path, capsys, command):
    """`validate DIR` / `info DIR`: 'is a folder'; a missing file: 'no such file'; exit 2."""
    for path, fragment in ((tmp_path, "is a folder, not an instance file"),
                           (tmp_path / "gone.json", "no such file")):
        assert sh_opt.cli.main([command, str(path)]) == 2
        out = capsys.readouterr()
        text = (out.out + out.err).strip()
        assert f"{path}: {fragment}" in text and "Traceback" not in text
        assert len(text.splitlines()) == 1


# ---------------------------------------------------------------------- registry
def test_registry_lists_every_format_without_importing_it():
    """`import sh_opt` and listing the formats import no format module, no jsonschema, no
    networkx: the registry holds lazy loaders, and nothing registers itself on import."""
    code = ("import sys, sh_opt; from sh_opt.formats import formats; "
            "names = list(formats()); "
            "mods = [m for m in ('sh_opt.formats.json_format', 'sh_opt.formats.dat_format', "
            "'sh_opt.formats.tpplib_format', 'sh_opt.formats.graphml_format', 'jsonschema', "
            "'networkx') if m in sys.modules]; print(names, mods)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True).stdout.strip()
    assert out == "['dat', 'dat-exp', 'json', 'tpplib', 'graphml'] []"


def test_the_registry_does_not_depend_on_tpp():
    """No cycle: sh_opt.formats imports nothing of sh_opt.tpp, and the TPP reader imports
    nothing of sh_opt.formats (it reads through sh_opt._io)."""
    root = Path(sh_opt.__file__).parent
    for path in (root / "formats").glob("*.py"):
        text = path.read_text()
        top = [ln for ln in text.splitlines() if ln.startswith(("from ", "import "))]
        assert not any("tpp" in ln for ln in top), path.name
    reader = (root / "tpp" / "reader.py").read_text()
    assert "formats" not in "".join(ln for ln in reader.splitlines() if "import" in ln)
