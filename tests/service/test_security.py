"""Security of the service, one behaviour per test (issue 12, item 7), on SQLite and PostgreSQL."""

from __future__ import annotations

import asyncio
import hashlib
import logging
from pathlib import Path

import pytest
from fastapi import Depends, FastAPI, Form, Request
from fastapi.testclient import TestClient

from sh_opt.service import accounts, csrf, services
from sh_opt.service.errors import install_handlers
from sh_opt.service.security import RateLimiter, token_hash

from ._svc import LAB, assert_error, bearer, png, upload


@pytest.fixture
def hunt(client, tokens) -> int:
    h = bearer(tokens["admin"])
    env = client.post("/api/environments", json=LAB, headers=h).json()["id"]
    return client.post("/api/hunts", json={"environment": env, "objects": ["plant", "ball"],
                                           "robot": "r1"}, headers=h).json()["id"]


def _concrete(path: str) -> str:
    return (path.replace("{env_id}", "1").replace("{hunt_id}", "1")
            .replace("{proof_id}", "1"))


def test_every_write_needs_authentication(client, hunt):
    """Every POST/PUT/PATCH/DELETE route of the API (read from /openapi.json, so a new route
    is covered too) answers 401 without credentials — except logging in itself."""
    spec = client.get("/openapi.json").json()
    writes = [(p, m) for p, ops in spec["paths"].items() for m in ops
              if m in ("post", "put", "patch", "delete")]
    assert len(writes) >= 10
    for path, method in writes:
        if path == "/api/session" and method == "post":
            continue
        r = client.request(method.upper(), _concrete(path), json={})
        assert r.status_code == 401, (method, path, r.status_code, r.text)
        assert_error(r, 401)


def test_a_robot_touches_only_its_own_hunts(client, tokens, hunt):
    """r2 can neither read, start, finish, abort, upload to, nor see the proofs of r1's hunt."""
    pid = upload(client, tokens["r1"], hunt, "plant", "gc_2").json()["id"]
    h = bearer(tokens["r2"])
    for method, path in [("GET", f"/api/hunts/{hunt}"), ("GET", f"/api/hunts/{hunt}/summary"),
                         ("GET", f"/api/hunts/{hunt}/proofs"), ("POST", f"/api/hunts/{hunt}/start"),
                         ("POST", f"/api/hunts/{hunt}/finish"),
                         ("POST", f"/api/hunts/{hunt}/abort"), ("GET", f"/api/proofs/{pid}"),
                         ("GET", f"/api/proofs/{pid}/image")]:
        assert_error(client.request(method, path, headers=h, json={} if method == "POST"
                                    else None), 403, "not_your_hunt")
    assert_error(upload(client, tokens["r2"], hunt, "ball", "kitchen"), 403, "not_your_hunt")
    assert_error(client.post(f"/api/proofs/{pid}/verdict", json={"verdict": "verified"},
                             headers=h), 403)
    assert client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r1"])).json()[
        "state"] == "running"


def _multipart(fields: dict[str, str], image: bytes) -> tuple[bytes, bytes]:
    b = b"XyZbOuNdArY"
    body = b"".join(b"--" + b + b'\r\nContent-Disposition: form-data; name="' + k.encode()
                    + b'"\r\n\r\n' + v.encode() + b"\r\n" for k, v in fields.items())
    body += (b"--" + b + b'\r\nContent-Disposition: form-data; name="image"; filename="x.png"'
             b"\r\nContent-Type: image/png\r\n\r\n" + image + b"\r\n--" + b + b"--\r\n")
    return body, b"multipart/form-data; boundary=" + b


def _asgi_upload(app, token: str, hunt: int, body: bytes, ctype: bytes, chunk: int,
                 content_length: bool) -> tuple[int, int, int]:
    """Drive the ASGI app with a body in chunks; return (status, chunks pulled, chunks)."""
    chunks = [body[i:i + chunk] for i in range(0, len(body), chunk)]
    pulled = 0
    status: list[int] = []

    async def receive():
        nonlocal pulled
        if pulled < len(chunks):
            pulled += 1
            return {"type": "http.request", "body": chunks[pulled - 1],
                    "more_body": pulled < len(chunks)}
        await asyncio.sleep(3600)  # the client would keep the connection open

    async def send(msg):
        if msg["type"] == "http.response.start":
            status.append(msg["status"])

    headers = [(b"authorization", f"Bearer {token}".encode()), (b"content-type", ctype),
               (b"host", b"test")]
    if content_length:
        headers.append((b"content-length", str(len(body)).encode()))
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1",
             "method": "POST", "scheme": "http", "path": f"/api/hunts/{hunt}/proofs",
             "raw_path": f"/api/hunts/{hunt}/proofs".encode(), "query_string": b"",
             "root_path": "", "headers": headers, "client": ("127.0.0.1", 5000),
             "server": ("test", 80)}
    asyncio.run(asyncio.wait_for(app(scope, receive, send), 30))
    return status[0], pulled, len(chunks)


def test_upload_over_the_limit_is_refused_before_it_is_read(tmp_path, db_url):
    """A 20 MB upload against the 10 MB limit: 413 after reading just past the limit when
    streamed (no Content-Length), and before reading any of it with a Content-Length; a
    non-image is 415 after its first chunk. Nothing is left in the proofs folder."""
    from sh_opt.service.app import create_app
    from sh_opt.service.config import Settings

    settings = Settings(data_dir=tmp_path, db_url=db_url)
    app = create_app(settings, pages=False)
    with app.state.db.session() as s:
        admin = accounts.get_or_create_user(s, "a", "admin")
        _, robot = accounts.add_token(s, "r", "robot")
        env = services.create_environment(s, LAB)
        hunt = services.create_hunt(s, env.id, ["plant"], "r").id
        assert admin.id
    limit = settings.max_upload_bytes
    assert limit == 10 * 1024 * 1024
    image = png("big") + b"\0" * (2 * limit)
    body, ctype = _multipart({"object": "plant", "node": "gc_2"}, image)
    status, pulled, total = _asgi_upload(app, robot, hunt, body, ctype, 64 * 1024, False)
    assert status == 413
    assert pulled < total and pulled * 64 * 1024 <= limit + 2 * 64 * 1024
    status, pulled, _ = _asgi_upload(app, robot, hunt, body, ctype, 64 * 1024, True)
    assert (status, pulled) == (413, 0)
    text, ctype = _multipart({"object": "plant", "node": "gc_2"}, b"#!/bin/sh\n" * 100_000)
    status, pulled, total = _asgi_upload(app, robot, hunt, text, ctype, 64 * 1024, False)
    assert status == 415 and pulled == 1 < total
    leftovers = [p for p in settings.proofs_dir.rglob("*") if p.is_file()]
    assert leftovers == []
    app.state.db.dispose()


def test_files_are_stored_under_their_sha256_only(client, tokens, hunt, app):
    """A client file name with a path (../../x) never reaches the disk: the only file is
    proofs/<sha256>.png, inside the proofs folder, with the uploaded bytes."""
    img = png("stored")
    r = upload(client, tokens["r1"], hunt, "plant", "gc_2", image=img,
               filename="../../../etc/evil.png")
    assert r.status_code == 201
    sha = hashlib.sha256(img).hexdigest()
    assert r.json()["image_sha256"] == sha
    root: Path = app.state.settings.proofs_dir
    files = [p for p in root.rglob("*") if p.is_file()]
    assert files == [root / f"{sha}.png"]
    assert files[0].read_bytes() == img
    data_dir = app.state.settings.data_dir
    assert not any("evil" in p.name for p in data_dir.parent.rglob("*"))


def _session_client(app, client, name: str, password: str):
    with app.state.db.session() as s:
        services.create_user(s, name, "verifier", password)
    r = client.post("/api/session", json={"name": name, "password": password})
    assert r.status_code == 200, r.text
    return r


def test_session_cookies_are_httponly_and_samesite_lax(app, client):
    """The session and CSRF cookies set at log-in are HttpOnly, SameSite=Lax, Path=/."""
    r = _session_client(app, client, "val", "pw-val-1")
    cookies = r.headers.get_list("set-cookie")
    for name in ("sh_session=", "sh_csrf="):
        line = next(c for c in cookies if c.startswith(name))
        low = line.lower()
        assert "httponly" in low and "samesite=lax" in low and "path=/" in low, line
    assert client.get("/api/me").json()["name"] == "val"  # the cookie authenticates
    assert client.delete("/api/session", headers={"X-CSRF-Token": r.json()["csrf_token"]}
                         ).status_code == 200
    assert_error(client.get("/api/me"), 401)  # logged out on the server side


def test_cookie_writes_need_the_csrf_token(app, client, tokens, hunt):
    """With the session cookie, a write without X-CSRF-Token (what another site's form
    would send) is 403 csrf_failed; with the token from log-in it passes."""
    pid = upload(client, tokens["r1"], hunt, "plant", "gc_2").json()["id"]
    r = _session_client(app, client, "val", "pw-val-1")
    url = f"/api/proofs/{pid}/verdict"
    assert_error(client.post(url, json={"verdict": "verified"}), 403, "csrf_failed")
    assert_error(client.post(url, json={"verdict": "verified"},
                             headers={"X-CSRF-Token": "forged.0000"}), 403, "csrf_failed")
    ok = client.post(url, json={"verdict": "verified"},
                     headers={"X-CSRF-Token": r.json()["csrf_token"]})
    assert ok.status_code == 200 and ok.json()["state"] == "verified"


def test_csrf_protect_guards_forms(app):
    """csrf.protect on a form route: no token, a wrong one, or an unsigned copy of the cookie
    are 403; the token rendered by csrf.token (and its cookie) passes."""

    mini = FastAPI()
    mini.state.secret = app.state.secret
    mini.state.settings = app.state.settings
    install_handlers(mini)
    mini.add_middleware(csrf.CSRFCookieMiddleware)

    @mini.get("/form")
    def form(request: Request) -> dict:
        return {"csrf": csrf.token(request)}

    @mini.post("/form", dependencies=[Depends(csrf.protect)])
    def post(x: str = Form(...)) -> dict:
        return {"x": x}

    with TestClient(mini) as c:
        assert_error(c.post("/form", data={"x": "1"}), 403, "csrf_failed")
        tok = c.get("/form").json()["csrf"]
        assert c.cookies.get(csrf.COOKIE) == tok
        assert_error(c.post("/form", data={"x": "1", "csrf_token": tok + "x"}), 403)
        assert c.post("/form", data={"x": "1", "csrf_token": tok}).json() == {"x": "1"}
        c.cookies.set(csrf.COOKIE, "abc.def")
        assert_error(c.post("/form", data={"x": "1", "csrf_token": "abc.def"}), 403)


def test_login_is_rate_limited_per_user_and_address(app, client):
    """Five wrong passwords, then 429 with Retry-After even for the right one; another user
    from the same address is not blocked."""
    with app.state.db.session() as s:
        services.create_user(s, "vic", "verifier", "right-pw-1")
        services.create_user(s, "wes", "verifier", "right-pw-2")
    for _ in range(5):
        assert_error(client.post("/api/session", json={"name": "vic", "password": "wrong"}),
                     401, "bad_credentials")
    r = client.post("/api/session", json={"name": "vic", "password": "right-pw-1"})
    assert_error(r, 429, "rate_limited")
    assert int(r.headers["retry-after"]) >= 1
    assert client.post("/api/session", json={"name": "wes", "password": "right-pw-2"}
                       ).status_code == 200
    # unknown users and robots get the same answer as a wrong password
    assert_error(client.post("/api/session", json={"name": "nobody", "password": "x"}), 401,
                 "bad_credentials")


def test_rate_limiter_window_slides():
    """5 events per 60 s: the 6th is blocked until the first is 60 s old; reset clears."""
    now = [0.0]
    lim = RateLimiter(5, 60.0, clock=lambda: now[0])
    for t in range(5):
        now[0] = float(t)
        assert lim.blocked("k") == 0
        lim.hit("k")
    assert lim.blocked("k") == pytest.approx(56.0)
    assert lim.blocked("other") == 0
    now[0] = 60.0
    assert lim.blocked("k") == 0
    lim.reset("k")
    assert lim._events == {}


def test_sql_metacharacters_are_stored_literally(client, tokens):
    """An object named with quotes, a semicolon and a comment is stored and found as given;
    the tables are intact (every query is parametrised through the ORM)."""
    evil = "mug'); DROP TABLE proofs; --"
    h = bearer(tokens["admin"])
    lab = {**LAB, "objects": [*LAB["objects"], {"name": evil, "placements": [
        {"nodes": ["kitchen"], "p": 1.0}]}]}
    env = client.post("/api/environments", json=lab, headers=h).json()["id"]
    task = client.post(f"/api/environments/{env}/tasks", json={"object": 'x" OR 1=1 --'},
                       headers=h)
    assert task.status_code == 201
    hunt = client.post("/api/hunts", json={"environment": env, "objects": [evil, 'x" OR 1=1 --'],
                                           "robot": "r1"}, headers=h).json()["id"]
    r = upload(client, tokens["r1"], hunt, evil, "kitchen")
    assert r.status_code == 201 and r.json()["object"] == evil
    assert client.get(f"/api/proofs/{r.json()['id']}", headers=h).json()["object"] == evil
    assert client.get(f"/api/hunts/{hunt}", headers=h).json()["objects"] == [
        evil, 'x" OR 1=1 --']
    assert len(client.get("/api/proofs", headers=h).json()) == 1


def test_secrets_are_never_logged(app, client, caplog, capsys, tmp_path):
    """Every logger at DEBUG (SQL statements with their parameters included) while tokens are
    made (library and CLI), used, and a password is set and used to log in: neither a token
    nor the password appears in the logs; the token database holds only its SHA-256."""
    from sh_opt.cli import main

    caplog.set_level(logging.DEBUG)
    for name in ("sqlalchemy.engine", "sqlalchemy", "alembic", "uvicorn", "fastapi", "httpx"):
        logging.getLogger(name).setLevel(logging.DEBUG)
    try:
        with app.state.db.session() as s:
            _, token = accounts.add_token(s, "logbot", "robot")
            services.create_user(s, "logan", "verifier", "hunter2-password")
        assert client.get("/api/me", headers=bearer(token)).status_code == 200
        assert client.post("/api/session", json={"name": "logan",
                                                 "password": "hunter2-password"}).status_code == 200
        assert client.post("/api/session", json={"name": "logan",
                                                 "password": "wrong-password-x"}).status_code == 401
        assert main(["token", "add", "clibot", "--role", "robot",
                     "--data", str(tmp_path / "cli")]) == 0
    finally:
        for name in ("sqlalchemy.engine", "sqlalchemy", "alembic", "uvicorn", "fastapi",
                     "httpx"):
            logging.getLogger(name).setLevel(logging.NOTSET)
    cli_token = capsys.readouterr().out.strip()
    assert cli_token.startswith("sho_") and len(cli_token) > 40
    logs = caplog.text
    assert "SELECT" in logs  # the SQL was logged, so the check below means something
    for secret in (token, cli_token, "hunter2-password", "wrong-password-x"):
        assert secret not in logs
    assert token_hash(token) in logs or "api_tokens" in logs
    assert "logbot" in logs  # names are not secret
