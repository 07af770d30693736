"""The web pages, through the in-process client: status codes, roles, CSRF, the map, distances.

Everything goes through HTTP as a browser would (forms with their CSRF token, the session
cookie); proofs are uploaded through the REST API with the robot's token, as a robot would.
"""

from __future__ import annotations

import json
import re
import struct
import zlib

import pytest

pytest.importorskip("fastapi")

from fastapi.testclient import TestClient  # noqa: E402

from sh_opt import Instance  # noqa: E402
from sh_opt.service import accounts, services  # noqa: E402
from sh_opt.service.app import SAMPLE_LAB, create_app  # noqa: E402
from sh_opt.service.config import Settings  # noqa: E402
from sh_opt.service.web.distances import walk_length  # noqa: E402
from sh_opt.service.web.mapsvg import node_positions, render_map  # noqa: E402

PASSWORDS = {"ada": "ada-secret-1", "vera": "vera-secret-1"}


def png(seed: int = 0, size: int = 4) -> bytes:
    """A valid RGB PNG of ``size`` x ``size`` pixels whose colour depends on ``seed``."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    row = b"\x00" + bytes([(seed * 40) % 256, 120, 200]) * size
    raw = row * size
    ihdr = struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw))
            + chunk(b"IEND", b""))


BOTH_DATABASES = pytest.mark.parametrize("db_kind", ["sqlite", "postgresql"], indirect=True)
"""Run a page test on PostgreSQL too (the tests whose pages run their own queries)."""


@pytest.fixture
def db_kind(request: pytest.FixtureRequest) -> str:
    """SQLite unless a test asks for both (:data:`BOTH_DATABASES`): the pages' own SQL is a few
    read-only SELECTs, checked on PostgreSQL by the tests that exercise them; the backend's
    suite runs everything on both."""
    return getattr(request, "param", "sqlite")


@pytest.fixture(autouse=True)
def cheap_password_hashes(monkeypatch: pytest.MonkeyPatch) -> None:
    """argon2id with small parameters in these tests (~1 ms instead of ~0.1-0.8 s a hash):
    the pages' tests are about the pages; the real parameters are the backend's tests'."""
    from argon2 import PasswordHasher

    from sh_opt.service import security

    monkeypatch.setattr(
        security, "_hasher", lambda: PasswordHasher(time_cost=1, memory_cost=1024, parallelism=1)
    )


@pytest.fixture
def site(service_settings: Settings):
    """An app with an admin, a verifier, a robot (token), the lab and one hunt.

    ``service_settings`` comes from tests/service/conftest.py (a fresh database per test).
    """
    app = create_app(service_settings)
    with app.state.db.session() as s:
        accounts.add_user(s, "ada", "admin", PASSWORDS["ada"])
        accounts.add_user(s, "vera", "verifier", PASSWORDS["vera"])
        _, token = accounts.add_token(s, "robby", "robot")
        env = services.create_environment(s, json.loads(SAMPLE_LAB.read_text()), name="lab")
        hunt = services.create_hunt(s, env.id, ["plant", "ball"], "robby")
        ids = {"env": env.id, "hunt": hunt.id}
    with TestClient(app) as client:
        yield {"app": app, "client": client, "token": token, **ids}


def csrf_of(html: str) -> str:
    m = re.search(r'name="csrf_token" value="([^"]+)"', html)
    assert m, "no CSRF field in the form"
    return m.group(1)


def login(client: TestClient, name: str, password: str | None = None):
    form = client.get("/login")
    assert form.status_code == 200
    return client.post(
        "/login",
        data={"name": name, "password": password or PASSWORDS[name], "next": "/",
              "csrf_token": csrf_of(form.text)},
        follow_redirects=False,
    )


def upload(site, obj: str, node: str, seed: int = 0) -> int:
    r = site["client"].post(
        f"/api/hunts/{site['hunt']}/proofs",
        headers={"Authorization": f"Bearer {site['token']}"},
        data={"object": obj, "node": node},
        files={"image": ("x.png", png(seed), "image/png")},
    )
    assert r.status_code == 201, r.text
    return r.json()["id"]


def kb_p(html: str, node: str) -> float:
    """The probability the map shows at ``node`` (its ``data-p`` attribute)."""
    m = re.search(rf'class="node" data-node="{re.escape(node)}" data-p="([0-9.]+)"', html)
    assert m, f"node {node} not on the map"
    return float(m.group(1))


# --------------------------------------------------------------------------- log in / out
def test_pages_redirect_to_login_without_a_session(site):
    """Every page but /login sends an anonymous visitor to the login form, keeping the target."""
    c = site["client"]
    for path in ["/", "/environments", f"/environments/{site['env']}", "/hunts/new", "/proofs",
                 "/robots", f"/hunts/{site['hunt']}"]:
        r = c.get(path, follow_redirects=False)
        assert r.status_code == 303, path
        assert r.headers["location"].startswith("/login?next="), path
    assert c.get("/login").status_code == 200


@BOTH_DATABASES
def test_login_sets_a_session_and_logout_ends_it(site):
    """A right password logs in (303 to next, HttpOnly session cookie); logout ends it."""
    c = site["client"]
    r = login(c, "vera")
    assert r.status_code == 303 and r.headers["location"] == "/"
    cookies = r.headers.get_list("set-cookie")
    session_cookie = next(h for h in cookies if h.startswith("sh_session="))
    assert "HttpOnly" in session_cookie and "SameSite=lax" in session_cookie.replace("Lax", "lax")
    page = c.get("/")
    assert page.status_code == 200 and "vera" in page.text
    r = c.post("/logout", data={"csrf_token": csrf_of(page.text)}, follow_redirects=False)
    assert r.status_code == 303
    assert c.get("/", follow_redirects=False).status_code == 303


def test_wrong_password_is_refused_then_rate_limited(site):
    """Five wrong passwords give 401; the sixth try, even with the right password, 429."""
    c = site["client"]
    for _ in range(5):
        r = login(c, "ada", "wrong")
        assert r.status_code == 401 and "Wrong name or password" in r.text
    r = login(c, "ada")
    assert r.status_code == 429 and "Too many failed attempts" in r.text
    assert c.get("/", follow_redirects=False).status_code == 303


def test_login_refuses_a_post_without_csrf_token(site):
    """The login form is CSRF-protected too (no login CSRF)."""
    c = site["client"]
    c.get("/login")
    r = c.post("/login", data={"name": "ada", "password": PASSWORDS["ada"]},
               follow_redirects=False)
    assert r.status_code == 403
    assert "sh_session" not in r.headers.get("set-cookie", "")


def test_login_next_goes_nowhere_outside_the_site(site):
    """An open redirect is not possible: ``next=//evil`` lands on ``/``."""
    c = site["client"]
    form = c.get("/login?next=//evil.example/x")
    assert 'value="/"' in form.text
    r = c.post("/login", data={"name": "ada", "password": PASSWORDS["ada"],
                               "next": "https://evil.example/", "csrf_token": csrf_of(form.text)},
               follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"] == "/"


def test_a_robot_cannot_log_in_to_the_pages(site):
    """Robots have tokens, not passwords: the page login refuses them."""
    assert login(site["client"], "robby", site["token"]).status_code == 401


# --------------------------------------------------------------------------- roles
def test_verifier_may_read_but_not_compose(site):
    """A verifier sees every page but the composing ones (403 HTML page), and no compose form."""
    c = site["client"]
    login(c, "vera")
    for path in ["/", "/environments", f"/environments/{site['env']}", "/proofs", "/robots",
                 f"/hunts/{site['hunt']}"]:
        assert c.get(path).status_code == 200, path
    r = c.get("/hunts/new")
    assert r.status_code == 403 and "text/html" in r.headers["content-type"]
    assert "for admin" in r.text
    page = c.get("/environments")
    assert 'id="env-form"' not in page.text
    r = c.post("/hunts", data={"csrf_token": csrf_of(page.text), "environment": site["env"],
                               "objects": ["plant"], "robot": "robby"}, follow_redirects=False)
    assert r.status_code == 403
    with site["app"].state.db.session() as s:
        assert len(services.list_hunts(s)) == 1


def test_unknown_ids_are_404_pages(site):
    c = site["client"]
    login(c, "ada")
    for path in ["/environments/999", "/hunts/999", "/proofs/999", "/proofs/999/image",
                 f"/environments/{site['env']}?object=unicorn"]:
        r = c.get(path)
        assert r.status_code == 404, path
    assert "unicorn" in c.get(f"/environments/{site['env']}?object=unicorn").text


# --------------------------------------------------------------------------- compose
@BOTH_DATABASES
def test_admin_composes_a_task_and_a_hunt(site):
    """Add a task for a new object, then a hunt for it and the plant, assigned to the robot."""
    c = site["client"]
    login(c, "ada")
    page = c.get(f"/environments/{site['env']}")
    r = c.post(f"/environments/{site['env']}/tasks",
               data={"csrf_token": csrf_of(page.text), "object": "mug",
                     "description": "Find the mug and take a picture"}, follow_redirects=False)
    assert r.status_code == 303
    form = c.get(f"/hunts/new?environment={site['env']}")
    assert form.status_code == 200
    assert 'value="mug"' in form.text and 'value="robby"' in form.text
    r = c.post("/hunts", data={"csrf_token": csrf_of(form.text), "environment": site["env"],
                               "objects": ["plant", "mug"], "robot": "robby"},
               follow_redirects=False)
    assert r.status_code == 303
    hunt_id = int(r.headers["location"].split("/")[2].split("?")[0])
    with site["app"].state.db.session() as s:
        hunt = services.get_hunt(s, hunt_id)
        assert hunt.objects == ["plant", "mug"] and hunt.robot.name == "robby"
        plan = Instance.from_dict(json.loads(hunt.instance_json))
    # the new object has no typed-in prior: uniform over the 8 nodes (the paper's appendix)
    mug = plan.objects[plan.object_index["mug"]]
    assert sorted(round(p.prob, 12) for p in mug.placements) == [0.125] * 8
    assert "Hunt created" in c.get(r.headers["location"]).text


def test_compose_errors_are_shown_on_the_form(site):
    """No object chosen, or an unknown robot: the form comes back with the message (422)."""
    c = site["client"]
    login(c, "ada")
    form = c.get(f"/hunts/new?environment={site['env']}")
    token = csrf_of(form.text)
    r = c.post("/hunts", data={"csrf_token": token, "environment": site["env"], "robot": "robby"})
    assert r.status_code == 422 and "choose at least one object" in r.text
    r = c.post("/hunts", data={"csrf_token": token, "environment": site["env"],
                               "objects": ["plant"], "robot": "nobody"})
    assert r.status_code == 422 and "unknown robot" in r.text


def test_admin_adds_an_environment_from_a_json_file(site):
    c = site["client"]
    login(c, "ada")
    page = c.get("/environments")
    inst = Instance.from_coords({"a": (0, 0), "b": (3, 4)}, {"key": {"b": 1.0}})
    r = c.post("/environments", data={"csrf_token": csrf_of(page.text), "name": "tiny"},
               files={"instance": ("t.json", json.dumps(inst.to_dict()), "application/json")},
               follow_redirects=False)
    assert r.status_code == 303
    env_page = c.get(r.headers["location"])
    assert env_page.status_code == 200 and "tiny" in env_page.text
    assert kb_p(env_page.text, "b") == pytest.approx(1.0)
    bad = c.post("/environments", data={"csrf_token": csrf_of(page.text)},
                 files={"instance": ("t.json", b"{not json", "application/json")})
    assert bad.status_code == 422 and "not JSON" in bad.text


# --------------------------------------------------------------------------- CSRF
@pytest.mark.parametrize("path,data", [
    ("/proofs/{proof}/verdict", {"verdict": "verified"}),
    ("/hunts", {"environment": "{env}", "objects": "plant", "robot": "robby"}),
    ("/environments/{env}/tasks", {"object": "mug"}),
    ("/logout", {}),
])
def test_every_form_post_is_refused_without_the_csrf_token(site, path, data):
    """A logged-in admin's POST without the token, or with a forged one, is a 403 and changes
    nothing."""
    proof = upload(site, "plant", "whiteboard")
    c = site["client"]
    login(c, "ada")
    url = path.format(proof=proof, env=site["env"])
    body = {k: v.format(env=site["env"]) for k, v in data.items()}
    assert c.post(url, data=body, follow_redirects=False).status_code == 403
    forged = {**body, "csrf_token": "abc.def"}
    assert c.post(url, data=forged, follow_redirects=False).status_code == 403
    with site["app"].state.db.session() as s:
        assert services.get_proof(s, proof).state == "unverified"
        assert len(services.list_hunts(s)) == 1
        assert services.list_tasks(s, site["env"]) == []
    assert c.get("/", follow_redirects=False).status_code == 200  # still logged in


# --------------------------------------------------------------------------- review
@BOTH_DATABASES
def test_review_shows_the_proof_and_approving_changes_the_map(site):
    """The verifier sees the picture, object, node, robot; approving writes the audit row and
    raises the node's probability on the map to the Dirichlet posterior mean."""
    proof = upload(site, "plant", "gc_2", seed=3)
    c = site["client"]
    login(c, "vera")
    queue = c.get("/proofs")
    assert f'href="/proofs/{proof}"' in queue.text and "robby" in queue.text
    page = c.get(f"/proofs/{proof}")
    assert page.status_code == 200
    for text in ["plant", "gc_2", "robby", f'src="/proofs/{proof}/image"', "No verdict yet"]:
        assert text in page.text
    img = c.get(f"/proofs/{proof}/image")
    assert img.status_code == 200 and img.headers["content-type"] == "image/png"
    assert img.content == png(3)
    before = kb_p(c.get(f"/environments/{site['env']}?object=plant").text, "gc_2")
    assert before == pytest.approx(0.1)  # the typed-in prior: plant at gc_2 with 0.1
    r = c.post(f"/proofs/{proof}/verdict",
               data={"csrf_token": csrf_of(page.text), "verdict": "verified"},
               follow_redirects=False)
    assert r.status_code == 303
    judged = c.get(r.headers["location"])
    assert "Proof approved" in judged.text and 'id="audit"' in judged.text
    assert re.search(r"<td>vera</td><td>unverified</td><td>verified</td>", judged.text)
    after = c.get(f"/environments/{site['env']}?object=plant").text
    # strength s = 2: (2 * 0.1 + 1) / (2 + 1) = 0.4; whiteboard (2 * 0.8) / 3
    assert kb_p(after, "gc_2") == pytest.approx(0.4)
    assert kb_p(after, "whiteboard") == pytest.approx(1.6 / 3)
    assert 'class="proof proof-verified"' in after
    # rejecting it again takes the find back out
    r = c.post(f"/proofs/{proof}/verdict",
               data={"csrf_token": csrf_of(judged.text), "verdict": "rejected"})
    assert r.status_code == 200 and "verified</td><td>rejected" in r.text
    assert kb_p(c.get(f"/environments/{site['env']}?object=plant").text, "gc_2") == \
        pytest.approx(0.1)


def test_an_unknown_verdict_is_refused(site):
    proof = upload(site, "ball", "kitchen")
    c = site["client"]
    login(c, "ada")
    page = c.get(f"/proofs/{proof}")
    r = c.post(f"/proofs/{proof}/verdict",
               data={"csrf_token": csrf_of(page.text), "verdict": "maybe"})
    assert r.status_code == 422
    with site["app"].state.db.session() as s:
        assert services.get_proof(s, proof).state == "unverified"


def test_page_text_is_escaped(site):
    """An object name with markup is shown as text, never as HTML (tasks, map, tables)."""
    c = site["client"]
    login(c, "ada")
    page = c.get(f"/environments/{site['env']}")
    c.post(f"/environments/{site['env']}/tasks",
           data={"csrf_token": csrf_of(page.text), "object": "<script>x</script>"})
    html = c.get(f"/environments/{site['env']}?object=<script>x</script>").text
    assert "<script>x</script>" not in html
    assert "&lt;script&gt;x&lt;/script&gt;" in html


# --------------------------------------------------------------------------- robots page
@BOTH_DATABASES
def test_robots_page_shows_travelled_against_the_realised_offline_optimum(site):
    """After both objects are found and verified the hunt shows the walk through the proofs
    (a lower bound, marked), the realised offline optimum and their ratio; the expected
    offline optimum of the plan is sh_opt's exact value."""
    import sh_opt

    p1 = upload(site, "ball", "kitchen", 1)
    p2 = upload(site, "plant", "whiteboard", 2)
    c = site["client"]
    login(c, "vera")
    row = c.get("/robots").text
    assert "robby" in row and f'data-hunt="{site["hunt"]}"' in row
    for p in (p1, p2):
        page = c.get(f"/proofs/{p}")
        c.post(f"/proofs/{p}/verdict", data={"csrf_token": csrf_of(page.text),
                                              "verdict": "verified"})
    html = c.get(f"/hunts/{site['hunt']}").text
    lab = sh_opt.read(SAMPLE_LAB)
    walk = walk_length(lab, ["kitchen", "whiteboard"])  # fc -> kitchen -> whiteboard
    assert walk == pytest.approx(18.6199 + 25.2168)
    # best open path from fc through {kitchen, whiteboard}: fc-whiteboard-kitchen or reverse
    c_ = lab.cost
    i = lab.node_index
    best = min(c_[i["fc"], i["kitchen"]] + c_[i["kitchen"], i["whiteboard"]],
               c_[i["fc"], i["whiteboard"]] + c_[i["whiteboard"], i["kitchen"]])
    cells = dict(re.findall(r'<td class="num (\w+)"[^>]*>([^<]*)', html))
    assert float(cells["travelled"]) == pytest.approx(walk, abs=0.006)
    assert "<sup>≥</sup>" in html
    assert float(cells["realised"]) == pytest.approx(best, abs=0.006)
    assert float(cells["ratio"]) == pytest.approx(walk / best, abs=0.006)
    with site["app"].state.db.session() as s:
        plan = Instance.from_dict(json.loads(services.get_hunt(s, site["hunt"]).instance_json))
    expected = sh_opt.evaluate(plan, "offline-optimal").expected_cost
    assert float(cells["expected"]) == pytest.approx(expected, abs=0.006)


def test_reported_distance_wins_over_the_proofs_walk(site):
    """A robot that reports its distance at the end is shown with that number, unmarked."""
    upload(site, "ball", "kitchen")
    with site["app"].state.db.session() as s:
        services.finish_hunt(s, services.get_hunt(s, site["hunt"]), travelled=123.5,
                             path=["fc", "gc_1", "kitchen"])
    c = site["client"]
    login(c, "ada")
    html = c.get("/robots").text
    assert "123.50" in html and "reported by the robot" in html


# --------------------------------------------------------------------------- the map itself
def test_map_positions_use_coordinates_else_a_deterministic_layout():
    """Coordinates are kept (north up); without them the layout is classical MDS of the
    costs: deterministic and distance-preserving on a Euclidean matrix."""
    coords = {"a": (0.0, 0.0), "b": (4.0, 0.0), "c": (4.0, 3.0), "d": (0.0, 3.0)}
    with_xy = Instance.from_coords(coords, {"m": {"c": 1.0}})
    pos = node_positions(with_xy)
    assert pos == {"a": (0.0, 0.75), "b": (1.0, 0.75), "c": (1.0, 0.0), "d": (0.0, 0.0)}
    names = list(coords)
    mat = [[((coords[u][0] - coords[v][0]) ** 2 + (coords[u][1] - coords[v][1]) ** 2) ** 0.5
            for v in names] for u in names]
    no_xy = Instance.from_matrix(mat, {"m": {"2": 1.0}})
    p1, p2 = node_positions(no_xy), node_positions(no_xy)
    assert p1 == p2
    pts = list(p1.values())
    scale = 4.0  # the longest side spans 1: unit distances times 4 are the costs
    for u in range(4):
        for v in range(4):
            d = ((pts[u][0] - pts[v][0]) ** 2 + (pts[u][1] - pts[v][1]) ** 2) ** 0.5
            assert d * scale == pytest.approx(mat[u][v], abs=1e-5)


def test_map_svg_has_one_node_per_place_sized_by_probability():
    lab = Instance.from_dict(json.loads(SAMPLE_LAB.read_text()))
    probs = {"whiteboard": 0.8, "gc_3": 0.1, "gc_2": 0.1}
    svg = render_map(lab, probs, proofs={"gc_2": "unverified"})
    nodes = re.findall(r'data-node="([^"]+)" data-p="([0-9.]+)"', svg)
    assert [n for n, _ in nodes] == list(lab.nodes)
    assert dict((n, float(p)) for n, p in nodes)["whiteboard"] == 0.8
    radii = {n: float(r) for n, r in re.findall(
        r'data-node="([^"]+)"[^>]*>(?:<title>[^<]*</title>)?(?:<circle class="start"[^>]*/>)?'
        r'<circle cx="[^"]+" cy="[^"]+" r="([0-9.]+)"', svg)}
    assert radii["whiteboard"] > radii["gc_2"] > radii["kitchen"]
    assert radii["gc_2"] == radii["gc_3"]
    assert svg.count('class="proof proof-unverified"') == 1


def test_pages_ignore_bearer_tokens(site):
    """A page takes only the browser session: an API token (even an admin's) logs no one in."""
    with site["app"].state.db.session() as s:
        _, admin_token = accounts.add_token(s, "ada", "admin")
    r = site["client"].get("/", headers={"Authorization": f"Bearer {admin_token}"},
                           follow_redirects=False)
    assert r.status_code == 303 and r.headers["location"].startswith("/login")


@BOTH_DATABASES
def test_robots_page_lists_each_robots_hunts_only(site):
    """A second robot's hunt appears under that robot, not under the first."""
    with site["app"].state.db.session() as s:
        accounts.add_token(s, "rover", "robot")
        other = services.create_hunt(s, site["env"], ["bear"], "rover").id
    c = site["client"]
    login(c, "vera")
    html = c.get("/robots").text
    robby, rover = html.index('id="robot-robby"'), html.index('id="robot-rover"')
    mine = html.index(f'data-hunt="{site["hunt"]}"')
    theirs = html.index(f'data-hunt="{other}"')
    assert robby < mine < rover < theirs  # robots by name, each followed by its own hunts


def test_pages_send_security_headers_and_the_api_is_left_alone(site):
    """Pages forbid framing (clickjacking of Approve) and foreign scripts; /api is untouched."""
    c = site["client"]
    page = c.get("/login")
    csp = page.headers["content-security-policy"]
    assert "frame-ancestors 'none'" in csp and "script-src 'self'" in csp
    assert page.headers["x-frame-options"] == "DENY"
    assert c.get("/static/style.css").headers["x-content-type-options"] == "nosniff"
    assert "content-security-policy" not in c.get("/health").headers


def test_admin_sets_the_prior_strength_and_the_map_follows(site):
    """With strength 8 one verified find at gc_2 gives (8 * 0.1 + 1) / 9 = 0.2."""
    proof = upload(site, "plant", "gc_2")
    c = site["client"]
    login(c, "ada")
    page = c.get(f"/proofs/{proof}")
    c.post(f"/proofs/{proof}/verdict", data={"csrf_token": csrf_of(page.text),
                                             "verdict": "verified"})
    env_page = c.get(f"/environments/{site['env']}")
    assert kb_p(env_page.text, "gc_2") == pytest.approx(0.4)
    r = c.post(f"/environments/{site['env']}/strength",
               data={"csrf_token": csrf_of(env_page.text), "strength": "8"},
               follow_redirects=False)
    assert r.status_code == 303
    assert kb_p(c.get(f"/environments/{site['env']}").text, "gc_2") == pytest.approx(0.2)
    bad = c.post(f"/environments/{site['env']}/strength",
                 data={"csrf_token": csrf_of(env_page.text), "strength": "-1"})
    assert bad.status_code == 422 and "positive" in bad.text
    login_as_verifier = TestClient(site["app"])
    login(login_as_verifier, "vera")
    vera_page = login_as_verifier.get(f"/environments/{site['env']}")
    assert 'id="strength-form"' not in vera_page.text
    refused = login_as_verifier.post(f"/environments/{site['env']}/strength",
                                     data={"csrf_token": csrf_of(vera_page.text),
                                           "strength": "1"})
    assert refused.status_code == 403


def test_the_proof_page_links_the_next_proof_awaiting_a_verdict(site):
    """A verifier goes through the queue: each proof page links the next unverified one."""
    first, second = upload(site, "plant", "gc_3", 1), upload(site, "ball", "kitchen", 2)
    c = site["client"]
    login(c, "vera")
    page = c.get(f"/proofs/{first}")
    assert f'href="/proofs/{second}" id="next-pending"' in page.text
    c.post(f"/proofs/{second}/verdict", data={"csrf_token": csrf_of(page.text),
                                              "verdict": "rejected"})
    assert 'id="next-pending"' not in c.get(f"/proofs/{first}").text


def test_map_layout_of_degenerate_maps():
    """All costs zero: the nodes go on a circle (distinct points); a line stays a line and is
    drawn centred, with no division by a zero extent."""
    flat = Instance.from_matrix([[0, 0, 0], [0, 0, 0], [0, 0, 0]], {"m": {"1": 1.0}})
    pos = node_positions(flat)
    assert len(set(pos.values())) == 3
    line = Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"m": {"1": 1.0}})
    pos = node_positions(line)
    assert {y for _, y in pos.values()} == {0.0}
    assert sorted(x for x, _ in pos.values()) == [0.0, 0.5, 1.0]
    svg = render_map(line, {"1": 1.0})
    ys = set(re.findall(r'<circle cx="[0-9.]+" cy="([0-9.]+)"', svg))
    assert ys == {"210.0"}  # the middle of the 420-unit-high drawing
