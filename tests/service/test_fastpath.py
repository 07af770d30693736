"""The Core hot paths (``sh_opt.service.fastpath``) agree with the ORM and keep the rules."""

from __future__ import annotations

import json

import pytest

from sh_opt.service import accounts, fastpath, services
from sh_opt.service.models import ApiToken
from sh_opt.service.security import token_hash
from sh_opt.service.storage import StoredImage

from ._svc import LAB, assert_error, bearer, png, upload


@pytest.fixture
def hunt(client, tokens) -> int:
    h = bearer(tokens["admin"])
    env = client.post("/api/environments", json=LAB, headers=h).json()["id"]
    return client.post("/api/hunts", json={"environment": env, "objects": ["plant", "ball"],
                                           "robot": "r1"}, headers=h).json()["id"]


def test_token_is_found_by_its_sha256_and_nothing_else(app, tokens):
    """The table holds the token's SHA-256 only; the lookup finds the user by it, and a token
    one character off, the digest itself used as a token, or a revoked token find nobody."""
    db = app.state.db
    tok = tokens["r1"]
    with db.session(write=False) as s:
        stored = {t.token_sha256 for t in s.query(ApiToken)}
    assert token_hash(tok) in stored and tok not in stored
    caller = db.read(lambda c: fastpath.caller_by_token(c, tok))
    assert (caller.name, caller.role) == ("r1", "robot")
    off = tok[:-1] + ("A" if tok[-1] != "A" else "B")
    assert db.read(lambda c: fastpath.caller_by_token(c, off)) is None
    assert db.read(lambda c: fastpath.caller_by_token(c, token_hash(tok))) is None
    with db.session() as s:
        assert accounts.revoke_token(s, tok) == 1
    assert db.read(lambda c: fastpath.caller_by_token(c, tok)) is None


def test_a_revoked_token_is_refused_at_once_on_the_fast_paths(app, client, tokens, hunt):
    """No cache: the next upload and download after a revocation are 401."""
    assert client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r1"])).status_code == 200
    with app.state.db.session() as s:
        accounts.revoke_token(s, tokens["r1"])
    assert_error(client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r1"])), 401,
                 "bad_token")
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2"), 401, "bad_token")


def test_hunt_download_equals_the_orm_hunt_dict(app, client, tokens, hunt):
    """``GET /api/hunts/{id}`` (one Core read, the instance spliced in) is exactly
    ``services.hunt_dict`` of the ORM, before and after the hunt started and finished."""
    r1 = bearer(tokens["r1"])
    for step in ("assigned", "start", "finish"):
        if step == "start":
            assert upload(client, tokens["r1"], hunt, "plant", "gc_2").status_code == 201
        if step == "finish":
            done = client.post(f"/api/hunts/{hunt}/finish",
                               json={"travelled": 3.5, "path": ["fc", "gc_2"]}, headers=r1)
            assert done.status_code == 200, done.text
        got = client.get(f"/api/hunts/{hunt}", headers=r1)
        assert got.status_code == 200 and got.headers["content-type"] == "application/json"
        with app.state.db.session(write=False) as s:
            want = services.hunt_dict(services.get_hunt(s, hunt), with_instance=True)
        assert got.json() == want
    assert want["state"] == "done" and want["path"] == ["fc", "gc_2"]


def test_hunt_download_keeps_the_access_rules(client, tokens, hunt):
    """Another robot: 403; people: 200; no hunt: 404; no token: 401."""
    assert_error(client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r2"])), 403,
                 "not_your_hunt")
    for who in ("admin", "verifier"):
        assert client.get(f"/api/hunts/{hunt}", headers=bearer(tokens[who])).status_code == 200
    assert_error(client.get("/api/hunts/999", headers=bearer(tokens["r1"])), 404)
    assert_error(client.get(f"/api/hunts/{hunt}"), 401, "missing_token")


def test_uploaded_proof_answer_equals_the_stored_row(app, client, tokens, hunt):
    """The 201 body is built from the values inserted; it equals what ``GET /api/proofs/{id}``
    reads back from the database, and the first proof started the hunt."""
    r = upload(client, tokens["r1"], hunt, "plant", "gc_2", image=png("row"))
    assert r.status_code == 201
    back = client.get(f"/api/proofs/{r.json()['id']}", headers=bearer(tokens["r1"]))
    assert back.json() == r.json()
    with app.state.db.session(write=False) as s:
        h = services.get_hunt(s, hunt)
        assert h.state == "running" and h.started_at is not None


def test_a_refused_field_stores_no_picture(app, client, tokens, hunt):
    """An unknown object or node is refused before the picture is written: no file."""
    assert_error(upload(client, tokens["r1"], hunt, "bear", "gc_2"), 422, "unknown_object")
    assert_error(upload(client, tokens["r1"], hunt, "plant", "moon"), 422, "unknown_node")
    proofs = app.state.settings.proofs_dir
    assert not proofs.exists() or not any(proofs.iterdir())


def test_insert_proof_with_a_used_key_returns_the_first_and_writes_nothing(app, tokens, hunt):
    """Two inserts with one key in one transaction (a retry racing its first try): the second
    gets the first proof and ``created=False``; one row is stored."""
    db = app.state.db
    ctx = db.read(lambda c: fastpath.upload_context(
        c, fastpath.caller_by_token(c, tokens["r1"]), hunt, "k1"))
    img = StoredImage("a" * 64, "png", 10)
    with db.session() as s:
        first, created1 = fastpath.insert_proof(s.connection(), ctx, "plant", "gc_2", img, "k1")
        again, created2 = fastpath.insert_proof(s.connection(), ctx, "ball", "gc_3", img, "k1")
    assert (created1, created2) == (True, False)
    assert again == first and again["object"] == "plant"
    with db.session(write=False) as s:
        assert len(services.list_proofs(s, hunt)) == 1


def test_upload_to_a_closed_hunt_is_409_and_stores_nothing(app, client, tokens, hunt):
    """The state is read in the write transaction: an aborted hunt takes no proof."""
    client.post(f"/api/hunts/{hunt}/abort", headers=bearer(tokens["r1"]))
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2"), 409, "hunt_closed")
    with app.state.db.session(write=False) as s:
        assert services.list_proofs(s, hunt) == []


def test_node_cache_holds_the_instance_nodes(app, tokens, hunt):
    """The cached node set of a hunt is that of its stored instance."""
    with app.state.db.session(write=False) as s:
        nodes = set(json.loads(services.get_hunt(s, hunt).instance_json)["nodes"])
    ctx = app.state.db.read(lambda c: fastpath.upload_context(
        c, fastpath.caller_by_token(c, tokens["r1"]), hunt, None))
    assert set(ctx.nodes) == nodes and "gc_2" in nodes
