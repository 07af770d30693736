"""The REST contract of issue 12, driven through HTTP (in-process), on SQLite and PostgreSQL."""

from __future__ import annotations

import copy

import pytest

from sh_opt import Instance
from sh_opt.routing import covering_path

from ._svc import JPEG, LAB, assert_error, bearer, png, upload


@pytest.fixture
def env(client, tokens) -> int:
    r = client.post("/api/environments", json=LAB, headers=bearer(tokens["admin"]))
    assert r.status_code == 201, r.text
    return r.json()["id"]


@pytest.fixture
def hunt(client, tokens, env) -> int:
    r = client.post("/api/hunts", json={"environment": env, "objects": ["plant", "ball"],
                                        "robot": "r1"}, headers=bearer(tokens["admin"]))
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_create_environment_returns_201_and_its_instance_is_the_typed_in_one(client, tokens, env):
    """POST /api/environments (admin) -> 201 {"id"}; GET .../instance gives the lab back."""
    r = client.get(f"/api/environments/{env}/instance", headers=bearer(tokens["r1"]))
    assert r.status_code == 200
    got = Instance.from_dict(r.json())
    lab = Instance.from_dict(LAB)
    assert got.nodes == lab.nodes and got.start == lab.start
    for o in lab.objects:
        g = got.objects[got.object_index[o.name]]
        assert {p.nodes: p.prob for p in g.placements} == pytest.approx(
            {p.nodes: p.prob for p in o.placements})


def test_environment_needs_an_admin_and_a_valid_instance(client, tokens):
    """401 without token, 403 for a verifier, 422 naming the instance field at fault."""
    assert_error(client.post("/api/environments", json=LAB), 401, "missing_token")
    assert_error(client.post("/api/environments", json=LAB, headers=bearer(tokens["verifier"])),
                 403, "wrong_role")
    bad = copy.deepcopy(LAB)
    bad["objects"][0]["placements"][0]["p"] = 0.5  # plant sums to 0.7
    err = assert_error(client.post("/api/environments", json=bad,
                                   headers=bearer(tokens["admin"])), 422, "invalid_instance")
    assert "plant" in err["message"] and err["field"].startswith("instance")
    assert_error(client.post("/api/environments", content=b"not json",
                             headers={**bearer(tokens["admin"]),
                                      "Content-Type": "application/json"}), 422)


def test_bad_or_revoked_token_is_401(client, tokens, app):
    """A wrong scheme, an unknown token and a revoked token are all 401 ``bad_token``."""
    from sh_opt.service import accounts

    assert_error(client.get("/api/me", headers={"Authorization": "Basic abc"}), 401, "bad_token")
    assert_error(client.get("/api/me", headers=bearer("sho_nope")), 401, "bad_token")
    assert client.get("/api/me", headers=bearer(tokens["r2"])).json()["name"] == "r2"
    with app.state.db.session() as s:
        assert accounts.revoke_token(s, tokens["r2"][:12]) == 1
    assert_error(client.get("/api/me", headers=bearer(tokens["r2"])), 401, "bad_token")


def test_create_hunt_validates_objects_robot_and_environment(client, tokens, env):
    """422 naming the unknown object, robot, environment; 403 for a robot; 201 otherwise."""
    h = bearer(tokens["admin"])
    err = assert_error(client.post("/api/hunts", json={"environment": env,
                                                        "objects": ["plant", "unicorn"],
                                                        "robot": "r1"}, headers=h),
                       422, "unknown_object", "objects")
    assert "'unicorn'" in err["message"]
    assert "'r9'" in assert_error(client.post("/api/hunts", json={
        "environment": env, "objects": ["plant"], "robot": "r9"}, headers=h), 422,
        "unknown_robot", "robot")["message"]
    assert_error(client.post("/api/hunts", json={"environment": 999, "objects": ["plant"],
                                                 "robot": "r1"}, headers=h), 422,
                 "unknown_environment", "environment")
    assert_error(client.post("/api/hunts", json={"environment": env, "objects": ["plant"],
                                                 "robot": "vera"}, headers=h), 422,
                 "unknown_robot")
    assert_error(client.post("/api/hunts", json={"environment": env, "objects": []},
                             headers=h), 422, "invalid_body")
    assert_error(client.post("/api/hunts", json={"environment": env, "objects": ["plant"],
                                                 "robot": "r1"},
                             headers=bearer(tokens["r1"])), 403, "wrong_role")


def test_get_hunt_is_for_its_robot_and_people_only(client, tokens, hunt):
    """GET /api/hunts/{id}: its robot, admins, verifiers 200 with the instance; others 403."""
    r = client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r1"]))
    assert r.status_code == 200
    body = r.json()
    assert body["state"] == "assigned" and body["objects"] == ["plant", "ball"]
    inst = Instance.from_dict(body["instance"])
    assert [o.name for o in inst.objects] == ["plant", "ball"]
    for who in ("admin", "verifier"):
        assert client.get(f"/api/hunts/{hunt}", headers=bearer(tokens[who])).status_code == 200
    assert_error(client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r2"])), 403,
                 "not_your_hunt")
    assert_error(client.get("/api/hunts/12345", headers=bearer(tokens["admin"])), 404,
                 "not_found")
    assert_error(client.get(f"/api/hunts/{hunt}"), 401)


def test_upload_proof_201_unverified_and_get_proof_shape(client, tokens, hunt):
    """POST proofs -> 201 {"id", "state": "unverified"}; GET /api/proofs/{id} has the fields."""
    r = upload(client, tokens["r1"], hunt, "plant", "whiteboard")
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["state"] == "unverified"
    got = client.get(f"/api/proofs/{body['id']}", headers=bearer(tokens["verifier"])).json()
    assert {k: got[k] for k in ("id", "state", "object", "node", "hunt")} == {
        "id": body["id"], "state": "unverified", "object": "plant", "node": "whiteboard",
        "hunt": hunt}
    assert client.get(f"/api/hunts/{hunt}", headers=bearer(tokens["r1"])).json()[
        "state"] == "running"  # the first proof starts the hunt


def test_upload_names_the_unknown_object_or_node(client, tokens, hunt):
    """422 with field ``object`` / ``node`` and the value in the message."""
    err = assert_error(upload(client, tokens["r1"], hunt, "bear", "whiteboard"), 422,
                       "unknown_object", "object")
    assert "'bear'" in err["message"]  # in the lab, but not in this hunt
    err = assert_error(upload(client, tokens["r1"], hunt, "plant", "attic"), 422,
                       "unknown_node", "node")
    assert "'attic'" in err["message"]
    r = client.post(f"/api/hunts/{hunt}/proofs", data={"object": "plant", "node": "gc_2"},
                    headers=bearer(tokens["r1"]))
    assert_error(r, 422)  # no image part (and not even multipart)


def test_upload_only_by_the_hunts_robot(client, tokens, hunt):
    """Another robot 403, a verifier 403, no token 401."""
    assert_error(upload(client, tokens["r2"], hunt, "plant", "gc_2"), 403, "not_your_hunt")
    assert_error(upload(client, tokens["verifier"], hunt, "plant", "gc_2"), 403, "wrong_role")
    r = client.post(f"/api/hunts/{hunt}/proofs", data={"object": "plant", "node": "gc_2"},
                    files={"image": ("p.png", png(), "image/png")})
    assert_error(r, 401)


def test_upload_type_checked_by_content_415(client, tokens, hunt):
    """A GIF or text named .png with type image/png is 415; a JPEG is accepted."""
    gif = b"GIF89a\x01\x00\x01\x00\x00\x00\x00;"
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2", image=gif), 415,
                 "unsupported_image", "image")
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2", image=b"hello world"),
                 415, "unsupported_image")
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2", image=b"\x89PNG"), 415)
    r = upload(client, tokens["r1"], hunt, "plant", "gc_2", image=JPEG, filename="a.jpg")
    assert r.status_code == 201 and r.json()["image_type"] == "jpeg"


def test_upload_over_the_limit_is_413(tmp_path, db_url):
    """An image one byte over the limit is refused with 413; one at the limit is stored."""
    from fastapi.testclient import TestClient

    from sh_opt.service.app import create_app
    from sh_opt.service.config import Settings

    from ._svc import make_token

    app = create_app(Settings(data_dir=tmp_path, db_url=db_url, max_upload_bytes=2000),
                     pages=False)
    admin, robot = make_token(app, "a", "admin"), make_token(app, "r", "robot")
    with TestClient(app) as c:
        env = c.post("/api/environments", json=LAB, headers=bearer(admin)).json()["id"]
        hunt = c.post("/api/hunts", json={"environment": env, "objects": ["plant"],
                                          "robot": "r"}, headers=bearer(admin)).json()["id"]
        base = png("big")
        exact = base + b"\0" * (2000 - len(base))
        assert upload(c, robot, hunt, "plant", "gc_2", image=exact).status_code == 201
        assert_error(upload(c, robot, hunt, "plant", "gc_2", image=exact + b"\0"), 413,
                     "image_too_large", "image")
    app.state.db.dispose()


def test_idempotency_key_returns_the_first_proof(client, tokens, hunt):
    """A retried upload with the same key returns 200 and the first proof; one row only."""
    r1 = upload(client, tokens["r1"], hunt, "plant", "whiteboard", key="k-1")
    r2 = upload(client, tokens["r1"], hunt, "plant", "whiteboard", key="k-1")
    assert r1.status_code == 201 and r2.status_code == 200
    assert r1.json()["id"] == r2.json()["id"]
    r3 = upload(client, tokens["r1"], hunt, "plant", "whiteboard", key="k-2")
    assert r3.status_code == 201 and r3.json()["id"] != r1.json()["id"]
    proofs = client.get(f"/api/hunts/{hunt}/proofs", headers=bearer(tokens["r1"])).json()
    assert [p["id"] for p in proofs] == [r1.json()["id"], r3.json()["id"]]


def test_verdict_by_verifier_or_admin_with_audit_log(client, tokens, hunt):
    """POST verdict: robot 403, bad verdict 422, verifier 200; the log says who and from->to."""
    pid = upload(client, tokens["r1"], hunt, "plant", "whiteboard").json()["id"]
    url = f"/api/proofs/{pid}/verdict"
    assert_error(client.post(url, json={"verdict": "verified"}, headers=bearer(tokens["r1"])),
                 403, "wrong_role")
    assert_error(client.post(url, json={"verdict": "maybe"},
                             headers=bearer(tokens["verifier"])), 422)
    assert_error(client.post("/api/proofs/999/verdict", json={"verdict": "verified"},
                             headers=bearer(tokens["verifier"])), 404)
    r = client.post(url, json={"verdict": "verified"}, headers=bearer(tokens["verifier"]))
    assert r.status_code == 200 and r.json()["state"] == "verified"
    r = client.post(url, json={"verdict": "rejected"}, headers=bearer(tokens["admin"]))
    assert r.json()["state"] == "rejected"
    log = client.get(f"/api/proofs/{pid}/verdicts", headers=bearer(tokens["admin"])).json()
    assert [(e["user"], e["from"], e["to"]) for e in log] == [
        ("vera", "unverified", "verified"), ("ada", "verified", "rejected")]
    assert all(e["at"].endswith("Z") for e in log)


def test_verified_finds_move_the_prior_and_rejected_ones_do_not(client, tokens, env, hunt):
    """Strength 2, plant typed-in {whiteboard .8, gc_3 .1, gc_2 .1}: one verified find at gc_2
    gives gc_2 (0.2 + 1) / 3 = 0.4, whiteboard 1.6 / 3; a rejected find changes nothing."""
    h = bearer(tokens["admin"])
    p1 = upload(client, tokens["r1"], hunt, "plant", "gc_2").json()["id"]
    p2 = upload(client, tokens["r1"], hunt, "ball", "kitchen").json()["id"]

    def plant() -> dict:
        inst = Instance.from_dict(client.get(f"/api/environments/{env}/instance",
                                             headers=h).json())
        obj = inst.objects[inst.object_index["plant"]]
        return {inst.nodes[p.nodes[0]]: p.prob for p in obj.placements}

    before = plant()
    client.post(f"/api/proofs/{p2}/verdict", json={"verdict": "rejected"}, headers=h)
    assert plant() == pytest.approx(before)
    client.post(f"/api/proofs/{p1}/verdict", json={"verdict": "verified"}, headers=h)
    assert plant() == pytest.approx({"whiteboard": 1.6 / 3, "gc_3": 0.2 / 3, "gc_2": 1.2 / 3})
    kb = client.get(f"/api/environments/{env}/knowledge", headers=h).json()
    k = next(o for o in kb["objects"] if o["name"] == "plant")
    assert k["nodes"]["gc_2"] == pytest.approx(0.4)
    assert sum(k["counts"]) == 1


def test_strength_is_a_per_environment_setting(client, tokens, env, hunt):
    """PATCH strength 8: one find at gc_2 gives (0.8 + 1) / 9 = 0.2."""
    h = bearer(tokens["admin"])
    pid = upload(client, tokens["r1"], hunt, "plant", "gc_2").json()["id"]
    client.post(f"/api/proofs/{pid}/verdict", json={"verdict": "verified"}, headers=h)
    assert client.patch(f"/api/environments/{env}", json={"strength": 8},
                        headers=h).json()["strength"] == 8
    assert_error(client.patch(f"/api/environments/{env}", json={"strength": 0}, headers=h), 422)
    kb = client.get(f"/api/environments/{env}/knowledge", headers=h).json()
    k = next(o for o in kb["objects"] if o["name"] == "plant")
    assert k["nodes"]["gc_2"] == pytest.approx(1.8 / 9)


def test_task_for_a_new_object_starts_uniform(client, tokens, env):
    """A task for an object not in the instance: uniform over the 8 lab nodes, huntable."""
    h = bearer(tokens["admin"])
    r = client.post(f"/api/environments/{env}/tasks", json={"object": "chair"}, headers=h)
    assert r.status_code == 201
    assert_error(client.post(f"/api/environments/{env}/tasks", json={"object": "chair"},
                             headers=h), 409)
    inst = Instance.from_dict(client.get(f"/api/environments/{env}/instance", headers=h).json())
    chair = inst.objects[inst.object_index["chair"]]
    assert [p.prob for p in chair.placements] == pytest.approx([1 / 8] * 8)
    r = client.post("/api/hunts", json={"environment": env, "objects": ["chair"],
                                        "robot": "r1"}, headers=h)
    assert r.status_code == 201
    tasks = client.get(f"/api/environments/{env}/tasks", headers=h).json()
    assert [t["object"] for t in tasks] == ["chair"]


def test_hunt_state_machine(client, tokens, hunt):
    """assigned -> running -> done; finishing twice or uploading to a done hunt is 409."""
    h = bearer(tokens["r1"])
    assert client.post(f"/api/hunts/{hunt}/start", headers=h).json()["state"] == "running"
    assert client.post(f"/api/hunts/{hunt}/start", headers=h).json()["state"] == "running"
    assert_error(client.post(f"/api/hunts/{hunt}/start", headers=bearer(tokens["r2"])), 403)
    assert_error(client.post(f"/api/hunts/{hunt}/start", headers=bearer(tokens["verifier"])),
                 403)
    r = client.post(f"/api/hunts/{hunt}/finish", json={"travelled": 12.5,
                                                       "path": ["fc", "whiteboard"]}, headers=h)
    assert r.json()["state"] == "done" and r.json()["travelled"] == 12.5
    assert_error(client.post(f"/api/hunts/{hunt}/finish", json={}, headers=h), 409,
                 "invalid_transition")
    assert_error(upload(client, tokens["r1"], hunt, "plant", "gc_2"), 409, "hunt_closed")
    assert_error(client.post(f"/api/hunts/{hunt}/abort", headers=h), 409)


def test_abort_and_finish_validate(client, tokens, env):
    """Abort an assigned hunt; finish refuses an unknown node in the path (422)."""
    h = bearer(tokens["admin"])
    mk = lambda: client.post("/api/hunts", json={"environment": env, "objects": ["ball"],  # noqa: E731
                                                 "robot": "r1"}, headers=h).json()["id"]
    a = mk()
    assert client.post(f"/api/hunts/{a}/abort", headers=h).json()["state"] == "aborted"
    b = mk()
    client.post(f"/api/hunts/{b}/start", headers=bearer(tokens["r1"]))
    assert_error(client.post(f"/api/hunts/{b}/finish", json={"path": ["fc", "attic"]},
                             headers=h), 422, "unknown_node", "path")
    assert_error(client.post(f"/api/hunts/{b}/finish", json={"travelled": -1}, headers=h), 422)


def test_lists_of_hunts_proofs_and_the_pending_queue(client, tokens, env, hunt):
    """A robot lists only its own hunts; verifiers see the pending queue oldest first."""
    h = bearer(tokens["admin"])
    other = client.post("/api/hunts", json={"environment": env, "objects": ["ball"],
                                            "robot": "r2"}, headers=h).json()["id"]
    assert [x["id"] for x in client.get("/api/hunts", headers=bearer(tokens["r1"])).json()] == [
        hunt]
    assert_error(client.get("/api/hunts?robot=r2", headers=bearer(tokens["r1"])), 403)
    assert {x["id"] for x in client.get("/api/hunts", headers=h).json()} == {hunt, other}
    assert [x["id"] for x in client.get("/api/hunts?robot=r2", headers=h).json()] == [other]
    assert client.get("/api/hunts?state=done", headers=h).json() == []
    a = upload(client, tokens["r1"], hunt, "plant", "gc_2").json()["id"]
    b = upload(client, tokens["r2"], other, "ball", "kitchen").json()["id"]
    assert [p["id"] for p in client.get("/api/proofs", headers=h).json()] == [a, b]
    client.post(f"/api/proofs/{a}/verdict", json={"verdict": "verified"}, headers=h)
    assert [p["id"] for p in client.get("/api/proofs",
                                        headers=bearer(tokens["verifier"])).json()] == [b]
    assert_error(client.get("/api/proofs", headers=bearer(tokens["r1"])), 403)
    assert_error(client.get(f"/api/hunts/{other}/proofs", headers=bearer(tokens["r1"])), 403)


def test_summary_offline_optimum_of_the_verified_finds(client, tokens, env, hunt):
    """Plant verified at whiteboard, ball at kitchen: the offline optimum is the shortest path
    from fc through both on the metric closure: fc-gc_1-whiteboard (3.1715 + 11.8067) then
    whiteboard-kitchen 25.2168 = 40.195 (kitchen first: 18.6199 + 25.2168 = 43.8367), computed
    only once both are verified."""
    h = bearer(tokens["admin"])
    p = upload(client, tokens["r1"], hunt, "plant", "whiteboard").json()["id"]
    q = upload(client, tokens["r1"], hunt, "ball", "kitchen").json()["id"]
    client.post(f"/api/proofs/{p}/verdict", json={"verdict": "verified"}, headers=h)
    s = client.get(f"/api/hunts/{hunt}/summary", headers=h).json()
    assert s["offline_optimum"] is None and s["proofs"]["verified"] == 1
    client.post(f"/api/proofs/{q}/verdict", json={"verdict": "verified"}, headers=h)
    s = client.get(f"/api/hunts/{hunt}/summary", headers=h).json()
    assert s["offline_optimum"] == pytest.approx(3.1715 + 11.8067 + 25.2168)
    lab = Instance.from_dict(LAB)
    groups = [frozenset([lab.node_index["whiteboard"]]), frozenset([lab.node_index["kitchen"]])]
    assert s["offline_optimum"] == pytest.approx(covering_path(lab.cost, lab.start, groups).cost)


def test_proof_image_is_served_with_its_type(client, tokens, hunt):
    """GET /api/proofs/{id}/image returns the bytes uploaded; another robot gets 403."""
    img = png("served")
    pid = upload(client, tokens["r1"], hunt, "plant", "gc_2", image=img).json()["id"]
    r = client.get(f"/api/proofs/{pid}/image", headers=bearer(tokens["verifier"]))
    assert r.status_code == 200 and r.content == img
    assert r.headers["content-type"] == "image/png"
    assert_error(client.get(f"/api/proofs/{pid}/image", headers=bearer(tokens["r2"])), 403)
    assert_error(client.get(f"/api/proofs/{pid}", headers=bearer(tokens["r2"])), 403)


def test_openapi_lists_the_contract(client):
    """/openapi.json serves every endpoint of the issue's contract."""
    spec = client.get("/openapi.json").json()
    paths = spec["paths"]
    for path, method in [("/api/environments", "post"),
                         ("/api/environments/{env_id}/instance", "get"),
                         ("/api/hunts", "post"), ("/api/hunts/{hunt_id}", "get"),
                         ("/api/hunts/{hunt_id}/proofs", "post"),
                         ("/api/proofs/{proof_id}/verdict", "post"),
                         ("/api/proofs/{proof_id}", "get")]:
        assert method in paths[path], (path, method)
    up = paths["/api/hunts/{hunt_id}/proofs"]["post"]
    assert set(up["requestBody"]["content"]["multipart/form-data"]["schema"]["properties"]) == {
        "object", "node", "image"}


def test_unknown_route_and_method_use_the_error_shape(client, tokens):
    """404 for an unknown path, 405 for a wrong method, 422 for a non-integer id."""
    assert_error(client.get("/api/nothing", headers=bearer(tokens["admin"])), 404)
    assert_error(client.delete("/api/hunts", headers=bearer(tokens["admin"])), 405)
    assert_error(client.get("/api/hunts/abc", headers=bearer(tokens["admin"])), 422)


def test_limits_tell_the_client_the_upload_limit(client, tokens):
    """GET /api/limits (any token): the image size limit and types."""
    r = client.get("/api/limits", headers=bearer(tokens["r1"]))
    assert r.json() == {"max_upload_bytes": 10 * 1024 * 1024, "image_types": ["png", "jpeg"]}
    assert_error(client.get("/api/limits"), 401)
