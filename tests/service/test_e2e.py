"""Stages A-J of the paper's appendix end to end on one machine: a real server subprocess,
the ``sh-opt robot`` command, a verifier, and the knowledge base learning (both databases)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from sh_opt import Instance
from sh_opt.client import Client, run_simulated_hunt

from ._svc import LAB, make_token_db


def _prior(client: Client, env: int, obj: str) -> dict[str, float]:
    inst = Instance.from_dict(client.get(f"/api/environments/{env}/instance"))
    o = inst.objects[inst.object_index[obj]]
    return {inst.nodes[p.nodes[0]]: p.prob for p in o.placements}


def test_stages_a_to_j(live_server, uniq):
    """(A) a task for a new object, (B) a hunt of three tasks for robot r1, (C-G) ``sh-opt
    robot`` downloads it, searches, uploads a picture per find, finishes; (H) a verifier
    approves; (I-J) the knowledge base's prior moves to (alpha + 1) / (s + 1) at each find
    and the next hunt plans on it."""
    admin = Client(live_server.url, make_token_db(live_server, uniq + "ada", "admin"))
    verifier = Client(live_server.url, make_token_db(live_server, uniq + "vera", "verifier"))
    robot_token = make_token_db(live_server, uniq + "r1", "robot")
    env = admin.post("/api/environments", LAB)["id"]
    admin.post(f"/api/environments/{env}/tasks", {"object": "chair"})            # A
    hunt = admin.post("/api/hunts", {"environment": env, "objects": ["plant", "ball", "chair"],
                                     "robot": uniq + "r1"})["id"]                        # B
    before = {o: _prior(admin, env, o) for o in ("plant", "ball", "chair")}
    out = subprocess.run(                                                         # C-G
        [sys.executable, "-m", "sh_opt", "robot", "--server", live_server.url, "--hunt",
         str(hunt), "--policy", "proximity", "--seed", "3", "--json"],
        capture_output=True, text=True, timeout=180,
        env={**__import__("os").environ, "SH_OPT_TOKEN": robot_token})
    assert out.returncode == 0, out.stderr
    run = json.loads(out.stdout)
    assert robot_token not in out.stdout + out.stderr
    assert sorted(p["object"] for p in run["proofs"]) == ["ball", "chair", "plant"]
    state = admin.get(f"/api/hunts/{hunt}")
    assert state["state"] == "done" and state["travelled"] == pytest.approx(run["travelled"])
    assert state["path"] == run["path"]
    for p in verifier.get(f"/api/proofs?environment={env}"):                       # H
        verifier.post(f"/api/proofs/{p['id']}/verdict", {"verdict": "verified"})
    assert verifier.get(f"/api/proofs?environment={env}") == []
    for p in run["proofs"]:                                                       # I
        prior = before[p["object"]]
        after = _prior(admin, env, p["object"])
        alpha = 2.0 * prior.get(p["node"], 0.0)
        assert after[p["node"]] == pytest.approx((alpha + 1) / 3)
        assert run["arrangement"][p["object"]] == p["node"]
    summary = admin.get(f"/api/hunts/{hunt}/summary")
    assert summary["offline_optimum"] <= run["travelled"] + 1e-9
    nxt = admin.post("/api/hunts", {"environment": env, "objects": ["chair"],
                                    "robot": uniq + "r1"})["id"]                          # J
    chair = Instance.from_dict(admin.get(f"/api/hunts/{nxt}")["instance"]).objects[0]
    probs = {p.prob for p in chair.placements}
    assert max(probs) == pytest.approx((2 / 8 + 1) / 3)


def test_the_knowledge_base_learns_a_world_unlike_its_prior(live_server, uniq):
    """20 hunts for the plant in a world where it is at gc_2 (.6), gc_3 (.3), whiteboard (.1)
    — the typed-in prior says whiteboard .8 — each find verified: the total-variation distance
    of the exported prior to the world falls from 0.7 to below 0.3 (bound: w * 0.7 +
    0.5 sqrt(K / C) = 0.7 * 2/22 + 0.5 sqrt(3/20) = 0.26 in expectation; a seeded run)."""
    admin = Client(live_server.url, make_token_db(live_server, uniq + "ada", "admin"))
    robot = Client(live_server.url, make_token_db(live_server, uniq + "r1", "robot"))
    env = admin.post("/api/environments", LAB)["id"]
    world_dict = json.loads(json.dumps(LAB))
    truth = {"gc_2": 0.6, "gc_3": 0.3, "whiteboard": 0.1}
    world_dict["objects"][0]["placements"] = [{"nodes": [v], "p": p} for v, p in truth.items()]
    world = Instance.from_dict(world_dict)

    def tv() -> float:
        prior = _prior(admin, env, "plant")
        return 0.5 * sum(abs(prior.get(v, 0) - truth.get(v, 0)) for v in set(prior) | set(truth))

    start = tv()
    assert start == pytest.approx(0.7)
    for i in range(20):
        hunt = admin.post("/api/hunts", {"environment": env, "objects": ["plant"],
                                         "robot": uniq + "r1"})["id"]
        run = run_simulated_hunt(robot, hunt, "proximity", seed=i, world=world)
        for p in run.proofs:
            admin.post(f"/api/proofs/{p['id']}/verdict", {"verdict": "verified"})
    assert tv() < 0.3
    finds = admin.get(f"/api/environments/{env}/knowledge")["objects"][0]
    assert finds["name"] == "plant" and sum(finds["counts"]) == 20


def test_client_refuses_an_oversized_picture_before_sending_it(live_server, uniq):
    """Over the real socket the server answers an oversized upload with 413 and closes; the
    client asks /api/limits first and raises the 413 itself, without sending the body."""
    from sh_opt.client import ClientError, synthetic_png

    admin = Client(live_server.url, make_token_db(live_server, uniq + "ada", "admin"))
    robot = Client(live_server.url, make_token_db(live_server, uniq + "r1", "robot"))
    env = admin.post("/api/environments", LAB)["id"]
    hunt = admin.post("/api/hunts", {"environment": env, "objects": ["plant"],
                                     "robot": uniq + "r1"})["id"]
    big = synthetic_png("big") + b"\0" * (10 * 1024 * 1024)
    with pytest.raises(ClientError) as err:
        robot.upload_proof(hunt, "plant", "gc_2", big)
    assert (err.value.status, err.value.code, err.value.field) == (413, "image_too_large",
                                                                    "image")
    assert admin.get(f"/api/hunts/{hunt}/proofs") == []
    ok = robot.upload_proof(hunt, "plant", "gc_2", synthetic_png("small") + b"\0" * 2_000_000)
    assert ok["state"] == "unverified" and ok["image_size"] > 2_000_000
