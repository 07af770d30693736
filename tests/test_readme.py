"""The README's commands and code blocks work on the shipped data, as a new user types them.

Every ``sh-opt`` command in the README's ``sh`` blocks must parse with today's command line
(options in ``[...]`` included, placeholders kept); the ones that are cheap on the shipped data
run for real, from a scratch folder (so ``--out my.json`` lands there), with their optional
``[...]`` options switched on. Two commands run with a smaller setting than printed, said
where they are listed: the 24-support bound with ``--time-limit 5`` instead of 60, and the
batch over ``suite/`` on the 20-file suite the README's ``generate --count 20`` line makes.
The README's Python blocks run with ``instances/generated`` (46 files, minutes with
``optimal``) replaced by a folder of two small generated instances.
"""

from __future__ import annotations

import glob
import json
import re
import shlex
from pathlib import Path

import pytest
from _paths import REPO, SHARED

from sh_opt import cli

README = REPO / "README.md"


def _blocks(lang: str) -> list[str]:
    text = README.read_text("utf-8")
    return [body for tag, body in re.findall(r"```(\w*)\n(.*?)```", text, re.S) if tag == lang]


def _commands() -> list[str]:
    """Every ``sh-opt ...`` command of the README's sh blocks, as printed (comments dropped)."""
    out = []
    for body in _blocks("sh"):
        for line in body.splitlines():
            code = re.split(r"\s#\s", " " + line, maxsplit=1)[0].strip()
            sub = re.search(r"\$\((sh-opt[^)]*)\)", code)
            if sub:
                code = sub.group(1)
            code = next((part.strip() for part in code.split("|") if "sh-opt" in part), "")
            if code.startswith("sh-opt "):
                out.append(code)
    return out


COMMANDS = _commands()


def _argv(command: str, *, optional: bool) -> list[str]:
    """The argument list: ``[...]`` parts kept (brackets removed) or dropped."""
    if optional:
        command = re.sub(r"\[([^\]]*)\]", r"\1", command)
    else:
        command = re.sub(r"\s*\[[^\]]*\]", "", command)
    return shlex.split(command)[1:]


def test_the_readme_shows_the_commands_this_test_knows():
    """The extraction finds the README's command lines (guards the parsing above)."""
    assert len(COMMANDS) >= 19
    verbs = {shlex.split(c)[1] for c in COMMANDS}
    assert {"validate", "info", "generate", "convert", "simulate", "evaluate", "solve", "bound",
            "batch", "experiment", "tpp", "token", "user", "robot"} <= verbs


@pytest.mark.parametrize("command", COMMANDS)
def test_every_readme_command_parses(command):
    """Each command, with and without its optional parts, is accepted by today's parser."""
    parser = cli.build_parser()
    for optional in (False, True):
        argv = _argv(command, optional=optional)
        if optional and any(tok in {"K", "S"} for tok in argv):  # placeholders for numbers
            continue
        args = parser.parse_args(argv)
        assert callable(args.run), command


#: README commands run for real: (the README's text, the change made for the test or None).
RUN = [
    ("sh-opt validate instances/paper/*.json ../shared/data/absim/*.dat", None),
    ("sh-opt info instances/paper/lab_incomplete.json", None),
    ("sh-opt generate --nodes 8 --seed 3 --out my.json", None),
    ("sh-opt generate --nodes 8 --count 20 --seed 0 --out suite/", None),
    ("sh-opt convert ../shared/data/absim/exp.dat exp.json", None),
    ("sh-opt simulate instances/paper/lab.json --policy all --hunts 10000 --seed 0", None),
    ("sh-opt simulate instances/paper/lab_incomplete.json --arrangements stored --movement walk",
     None),
    ("sh-opt evaluate instances/paper/lab.json --policy all", None),
    ("sh-opt solve instances/paper/lab.json --time-limit 60", None),
    ("sh-opt bound instances/generated/hard-8x3-s0.json --time-limit 60", ("60", "5")),
    ("sh-opt tpp solve ../shared/tpplib/EEuclideo.50.50.2.tpp --json", None),
    ("sh-opt batch 'suite/**/*.json' --policy prob-prox --policy optimal --method auto", None),
]


def _glob(command: str, argv: list[str], cwd: Path) -> list[str]:
    """Expand the patterns the shell would expand (not the quoted ones)."""
    quoted = set(re.findall(r"'([^']*)'", command))
    out = []
    for tok in argv:
        if "*" in tok and tok not in quoted:
            out.extend(sorted(glob.glob(tok, root_dir=cwd)) or [tok])
        else:
            out.append(tok)
    return out


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A scratch folder with ``instances`` and ``../shared`` where the README expects them."""
    if not SHARED.is_dir():
        pytest.skip(f"the shared data are not at {SHARED}")
    root = tmp_path_factory.mktemp("readme")
    work = root / "work"
    work.mkdir()
    (work / "instances").symlink_to(REPO / "instances")
    (root / "shared").symlink_to(SHARED)
    return work


def test_the_run_list_is_the_readmes_text():
    """Every command run below is printed in the README as it is listed here."""
    for command, _ in RUN:
        assert any(c.startswith(command) for c in COMMANDS), command


@pytest.mark.parametrize("command,change", RUN, ids=[c[7:40] for c, _ in RUN])
def test_readme_command_runs_on_the_shipped_data(command, change, scratch, monkeypatch, capsys):
    """The command, optional parts on, exits 0 on the shipped data (suite made first)."""
    monkeypatch.chdir(scratch)
    full = next(c for c in COMMANDS if c.startswith(command))
    if change is not None:
        assert change[0] in full
        full = full.replace(change[0], change[1])
    if "suite/" in full and not (scratch / "suite").is_dir():
        assert cli.main(["generate", "--nodes", "8", "--count", "20", "--seed", "0",
                         "--out", "suite/"]) == 0
    argv = _glob(full, _argv(full, optional=True), scratch)
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert code == 0, f"{full}: exit {code}\n{err}"
    if "--json" in argv and argv[0] == "tpp":
        res = json.loads(out)
        assert res["status"] == "optimal" and round(res["cost"]) == 1070  # the README's comment
    for tok in argv[argv.index("--out") + 1:argv.index("--out") + 2] if "--out" in argv else []:
        assert (scratch / tok).exists(), f"{full}: no {tok}"


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_python_block_runs(index, scratch, tmp_path, monkeypatch):
    """Each Python block of the README runs (``instances/generated`` made small, see above)."""
    import sh_opt
    from sh_opt.policies import base

    small = tmp_path / "generated"
    small.mkdir()
    for seed in (1, 2):
        sh_opt.write(sh_opt.generate(6, seed=seed), small / f"g{seed}.json")
    code = _blocks("python")[index].replace('"instances/generated"', repr(str(small)))
    monkeypatch.chdir(REPO)
    monkeypatch.setattr(base, "_REGISTRY", dict(base._REGISTRY))  # a block may register a policy
    exec(compile(code, f"README.md python block {index}", "exec"), {"__name__": "readme"})
