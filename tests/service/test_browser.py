"""The pages in a real headless browser: Chromium from Debian driven by Playwright.

One test walks stages A–I of the paper's workflow against a real server process: ``sh-opt
serve --sample-lab`` runs on a free loopback port over a database holding an admin, a
verifier and a robot, the admin logs in and composes a hunt with the form, the robot uploads a
picture through the REST API, a verifier logs in, looks at the knowledge-base map, approves the
proof and sees the map change: the probability drawn at the node rises from the typed-in 0.1 to
the Dirichlet posterior mean 0.4, and its circle grows.

Chromium is Debian's (``/usr/bin/chromium``; ``make test`` installs it when missing) and is
never downloaded by Playwright. Outside CI a machine without it skips the test with the reason;
under CI (``CI`` set) a missing browser is a failure, so the test cannot silently not run.
Every wait is bounded; the server and the browser are stopped whatever happens.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("fastapi")

CHROMIUM = os.environ.get("SH_OPT_CHROMIUM", "/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
]
"""The flags this machine needs (no sandbox as root; no background connections, which the
closed network refuses)."""

ACTION_TIMEOUT_MS = 15_000
SERVER_START_S = 60.0


def _missing(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"browser test cannot run in CI: {reason}")
    pytest.skip(reason)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _bootstrap(data: Path) -> str:
    """The people of the test in the server's database (what ``sh-opt user add`` and
    ``sh-opt token add`` do, in-process to spare three interpreter starts); the robot's token."""
    from sh_opt.service import accounts
    from sh_opt.service.config import Settings
    from sh_opt.service.db import Database, migrate

    data.mkdir(parents=True)
    db = Database(Settings(data_dir=data).url)
    try:
        migrate(db)
        with db.session() as s:
            accounts.add_user(s, "ada", "admin", "ada-secret-1")
            accounts.add_user(s, "vera", "verifier", "vera-secret-1")
            _, token = accounts.add_token(s, "robby", "robot")
    finally:
        db.dispose()
    return token


def _wait_up(url: str, proc: subprocess.Popen, log: Path) -> None:
    deadline = time.monotonic() + SERVER_START_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"server exited with {proc.returncode}:\n{log.read_text()[-3000:]}")
        try:
            with urllib.request.urlopen(url + "/health", timeout=2) as r:
                if r.status == 200:
                    return
        except OSError:
            time.sleep(0.2)
    pytest.fail(f"server not up after {SERVER_START_S} s:\n{log.read_text()[-3000:]}")


@pytest.fixture
def server(tmp_path: Path):
    """``sh-opt serve`` with the sample lab, an admin, a verifier and a robot token."""
    data = tmp_path / "data"
    token = _bootstrap(data)
    port = _free_port()
    log = tmp_path / "server.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "sh_opt", "serve", "--data", str(data), "--port", str(port),
             "--sample-lab"],
            stdout=out, stderr=subprocess.STDOUT,
        )
    url = f"http://127.0.0.1:{port}"
    try:
        _wait_up(url, proc, log)
        yield {"url": url, "token": token, "log": log}
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=15)


@pytest.fixture
def browser():
    """Debian's Chromium under Playwright (closed at the end)."""
    if not Path(CHROMIUM).exists():
        _missing(f"{CHROMIUM} not found (apt-get install chromium; `make test` does it)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _missing("playwright is not installed (it is in the 'test' extra)")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS,
                               timeout=ACTION_TIMEOUT_MS * 4)
        try:
            yield b
        finally:
            b.close()


def _upload(url: str, token: str, hunt: int, obj: str, node: str) -> int:
    import httpx

    from sh_opt.client import synthetic_png

    r = httpx.post(f"{url}/api/hunts/{hunt}/proofs", headers={"Authorization": f"Bearer {token}"},
                   data={"object": obj, "node": node},
                   files={"image": ("p.png", synthetic_png(f"{obj}@{node}"), "image/png")},
                   timeout=30)
    assert r.status_code == 201, r.text
    return int(r.json()["id"])


def _login(page, url: str, name: str, password: str) -> None:
    page.goto(f"{url}/")
    assert page.url.startswith(f"{url}/login")  # not logged in: sent to the form
    page.fill("input[name=name]", name)
    page.fill("input[name=password]", password)
    page.click("#login-form button[type=submit]")
    page.wait_for_url(f"{url}/")
    assert page.locator(".who").inner_text().startswith(name)


def _node(page, node: str) -> tuple[float, float, float]:
    """(data-p on the map, p in the table, drawn diameter in CSS pixels) of ``node``."""
    g = page.locator(f'svg.kb-map g.node[data-node="{node}"]')
    p_map = float(g.get_attribute("data-p"))
    p_table = float(page.locator(f'#kb-table tr[data-node="{node}"] .p-now').inner_text())
    box = g.locator("circle:not(.start):not(.proof)").bounding_box()
    assert box is not None
    return p_map, p_table, box["width"]


def test_log_in_compose_approve_and_see_the_map_change(server, browser, tmp_path):
    ctx = browser.new_context(viewport={"width": 1200, "height": 900})
    ctx.set_default_timeout(ACTION_TIMEOUT_MS)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    # a console error would be a blocked resource or script (the pages' CSP) or a failed load
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    try:
        _walk(page, server, tmp_path)
    except Exception:
        page.screenshot(path=str(tmp_path / "failure.png"), full_page=True)
        print(f"page {page.url}:\n{page.content()[:4000]}")
        print(f"server log:\n{server['log'].read_text()[-4000:]}")
        raise
    finally:
        ctx.close()
    assert errors == []


def _walk(page, server, tmp_path: Path) -> None:
    url = server["url"]

    # A/B: the admin logs in and composes a hunt for the plant, assigned to robby
    _login(page, url, "ada", "ada-secret-1")
    page.click("nav >> text=Compose hunt")
    page.select_option("select[name=environment]", label="lab")  # auto-submits (pages.js)
    page.wait_for_selector("#hunt-form")
    page.check("#hunt-form input[name=objects][value=plant]")
    page.select_option("#hunt-form select[name=robot]", "robby")
    page.click("#hunt-form button[type=submit]")
    page.wait_for_url("**/hunts/*")
    assert "Hunt created and assigned" in page.content()
    hunt = int(page.url.split("/hunts/")[1].split("?")[0])
    page.click("form.logout button")
    page.wait_for_url("**/login**")

    # C-G: the robot downloads nothing here; it uploads its picture of the plant at gc_2
    proof = _upload(url, server["token"], hunt, "plant", "gc_2")

    # the verifier logs in and looks at the plant's map before judging
    _login(page, url, "vera", "vera-secret-1")
    assert page.locator("#pending-count").inner_text() == "1"
    page.goto(f"{url}/environments/1?object=plant")
    p_map, p_table, d_before = _node(page, "gc_2")
    assert p_map == pytest.approx(0.1) and p_table == pytest.approx(0.1)
    assert page.locator('g.node[data-node="gc_2"] circle.proof-unverified').count() == 1

    # H: open the proof from the queue, see its picture, approve it
    page.click("nav >> text=Review proofs")
    page.click(f'#pending a[href="/proofs/{proof}"] >> nth=0')
    page.wait_for_url(f"**/proofs/{proof}")
    natural = page.eval_on_selector("img.proof-img", "img => img.naturalWidth")
    assert natural > 0  # the picture loaded
    assert page.locator("#proof-state").inner_text() == "unverified"
    page.click("#approve")
    page.wait_for_url(f"**/proofs/{proof}?flash=verified")
    assert page.locator("#proof-state").inner_text() == "verified"
    assert "vera" in page.locator("#audit").inner_text()

    # I: the map of the plant now shows the verified find at gc_2
    page.click("text=lab")  # the proof's environment link, on the proof's object
    page.wait_for_url("**/environments/1?object=plant")
    p_map, p_table, d_after = _node(page, "gc_2")
    assert p_map == pytest.approx(0.4) and p_table == pytest.approx(0.4)  # (2*0.1 + 1) / 3
    assert d_after > d_before
    assert page.locator('g.node[data-node="gc_2"] circle.proof-verified').count() == 1
    page.screenshot(path=str(tmp_path / "map-after-approval.png"), full_page=True)
    shots = os.environ.get("SH_OPT_SCREENSHOTS")
    if shots:
        Path(shots).mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(Path(shots) / "map-after-approval.png"), full_page=True)
