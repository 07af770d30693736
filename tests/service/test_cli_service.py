"""``sh-opt token / user / serve / robot``: output, database effects, errors (exit 2, one line)."""

from __future__ import annotations

import io
import json

import pytest

from sh_opt.cli import main
from sh_opt.service.config import Settings
from sh_opt.service.db import Database
from sh_opt.service.security import token_hash, verify_password


def _db(data) -> Database:
    return Database(Settings(data_dir=data).url)


def test_token_add_prints_one_token_and_stores_only_its_hash(tmp_path, capsys):
    """stdout is the token alone; the database has its SHA-256, not the token."""
    from sqlalchemy import select

    from sh_opt.service.models import ApiToken, User

    assert main(["token", "add", "r1", "--role", "robot", "--data", str(tmp_path)]) == 0
    token = capsys.readouterr().out
    assert token.endswith("\n") and token.count("\n") == 1
    token = token.strip()
    assert token.startswith("sho_") and len(token) == 4 + 43
    db = _db(tmp_path)
    with db.session(write=False) as s:
        row = s.scalars(select(ApiToken)).one()
        assert row.token_sha256 == token_hash(token) and row.prefix == token[:12]
        assert s.scalars(select(User)).one().role == "robot"
    raw = (tmp_path / "service.sqlite3").read_bytes()
    wal = tmp_path / "service.sqlite3-wal"
    raw += wal.read_bytes() if wal.exists() else b""
    assert token.encode() not in raw
    db.dispose()


def test_token_list_and_revoke(tmp_path, capsys):
    data = str(tmp_path)
    main(["token", "add", "ada", "--role", "admin", "--data", data])
    token = capsys.readouterr().out.strip()
    assert main(["token", "list", "--data", data]) == 0
    line = capsys.readouterr().out.strip()
    assert line.split("\t")[:3] == [token[:12], "ada", "admin"] and line.endswith("live")
    assert token not in line
    assert main(["token", "revoke", token[:12], "--data", data]) == 0
    capsys.readouterr()
    main(["token", "list", "--data", data])
    assert "revoked" in capsys.readouterr().out
    assert main(["token", "revoke", token[:12], "--data", data]) == 2
    assert "no live token" in capsys.readouterr().err


def test_user_add_reads_the_password_from_stdin(tmp_path, capsys, monkeypatch):
    """The password comes from stdin, is stored as argon2id and never printed."""
    from sqlalchemy import select

    from sh_opt.service.models import User

    monkeypatch.setattr("sys.stdin", io.StringIO("s3cret-pass\n"))
    assert main(["user", "add", "vera", "--role", "verifier", "--password-stdin",
                 "--data", str(tmp_path)]) == 0
    out = capsys.readouterr()
    assert "s3cret-pass" not in out.out + out.err
    db = _db(tmp_path)
    with db.session(write=False) as s:
        u = s.scalars(select(User).where(User.name == "vera")).one()
        assert u.password_hash.startswith("$argon2id$")
        assert verify_password(u.password_hash, "s3cret-pass")
        assert not verify_password(u.password_hash, "wrong")
    db.dispose()
    monkeypatch.setattr("sys.stdin", io.StringIO(""))
    assert main(["user", "add", "x", "--role", "admin", "--password-stdin",
                 "--data", str(tmp_path)]) == 2
    assert "no password" in capsys.readouterr().err


@pytest.mark.parametrize("argv,msg", [
    (["token", "add", "ada", "--role", "robot"], "exists with role 'admin'"),
    (["token", "add", " ada", "--role", "robot"], "surrounding spaces"),
    (["serve", "--port", "0"], "--port must be 1..65535"),
    (["serve", "--max-upload-mb", "0"], "--max-upload-mb must be positive"),
    (["robot", "--server", "http://127.0.0.1:9", "--token", "x", "--hunt", "1",
      "--policy", "no-such-policy"], "unknown policy 'no-such-policy'"),
    (["robot", "--server", "http://127.0.0.1:9", "--token", "x", "--hunt", "1",
      "--retries", "0"], "cannot reach http://127.0.0.1:9"),
    (["robot", "--server", "ftp://x", "--token", "x", "--hunt", "1"], "http:// or https://"),
    (["token", "list", "--db", "postgresql://nobody@127.0.0.1:9/none"],
     "cannot open the database"),
    (["serve", "--db", "bogus://x"], "cannot open the database: NoSuchModuleError"),
    (["token", "list", "--db", "not a url"], "cannot open the database: ArgumentError"),
])
def test_errors_exit_2_with_one_line(tmp_path, capsys, argv, msg):
    """Each bad call exits with 2 and one line on stderr, no traceback."""
    main(["token", "add", "ada", "--role", "admin", "--data", str(tmp_path)])
    capsys.readouterr()
    if argv[0] in ("token", "serve") and "--db" not in argv:
        argv = [*argv, "--data", str(tmp_path)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err, err
    assert err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize("argv", [["token", "list"], ["token", "revoke", "sho_x"],
                                  ["user", "list"]])
def test_listing_a_mistyped_data_folder_is_an_error_not_an_empty_database(
        tmp_path, capsys, argv):
    """`token list --data typo` created typo/service.sqlite3 and listed nothing (exit 0); the
    commands that only read or revoke now refuse a folder without the database: exit 2, one
    line naming it, nothing created."""
    data = tmp_path / "typo"
    assert main([*argv, "--data", str(data)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == (f"sh-opt: error: --data {data}: no hunt data there (no "
                           "service.sqlite3); sh-opt serve or token add creates it")
    assert not data.exists()


def test_an_unusable_database_url_creates_no_data_folder(tmp_path, capsys):
    """`serve --db bogus://x --data DIR`: exit 2, one line, and DIR is not created (it was
    created before the URL was tried, which then failed with a traceback)."""
    data = tmp_path / "hunt-data"
    assert main(["serve", "--db", "bogus://x", "--data", str(data)]) == 2
    assert "cannot open the database" in capsys.readouterr().err
    assert not data.exists()


def test_robot_json_against_an_in_process_server(tmp_path, capsys, monkeypatch):
    """``sh-opt robot --json`` runs a hunt end to end (the server here is in-process, reached
    through a patched transport), prints the run, and the hunt is done with its proofs."""
    from fastapi.testclient import TestClient

    from sh_opt.client import Client
    from sh_opt.service import accounts, services
    from sh_opt.service.app import create_app

    from ._svc import LAB

    app = create_app(Settings(data_dir=tmp_path), pages=False)
    with app.state.db.session() as s:
        _, robot = accounts.add_token(s, "r1", "robot")
        env = services.create_environment(s, LAB)
        hunt = services.create_hunt(s, env.id, ["plant", "bear"], "r1").id
    tc = TestClient(app)

    def fake_send(self, method, path, data, headers, resend):
        r = tc.request(method, path, content=data, headers=dict(headers))
        return r.status_code, r.headers, r.content

    monkeypatch.setattr(Client, "_send", fake_send)
    assert main(["robot", "--server", "http://robot.test", "--token", robot, "--hunt",
                 str(hunt), "--policy", "proximity", "--seed", "7", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert sorted(p["object"] for p in run["proofs"]) == ["bear", "plant"]
    for p in run["proofs"]:
        assert run["arrangement"][p["object"]] == p["node"]
        assert p["state"] == "unverified"
    with app.state.db.session(write=False) as s:
        h = services.get_hunt(s, hunt)
        assert h.state == "done" and h.travelled == pytest.approx(run["travelled"])
        assert len(services.list_proofs(s, hunt)) == 2
    app.state.db.dispose()


def test_the_sample_lab_shipped_with_the_service_is_the_repository_lab():
    """`--sample-lab` serves `sh_opt/service/data/lab.json`, a package-data copy of
    `instances/paper/lab.json`: the two must not drift apart."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    shipped = root / "sh_opt" / "service" / "data" / "lab.json"
    assert shipped.read_bytes() == (root / "instances" / "paper" / "lab.json").read_bytes()
