"""Small contracts: atomic writes name the user's path, write() refuses non-hunts, and the
registry refuses settings given with a policy object."""

from __future__ import annotations

import pytest

import sh_opt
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
