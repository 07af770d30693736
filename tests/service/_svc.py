"""Helpers of the service tests: the lab instance, pictures, uploads."""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

from sh_opt.client import synthetic_png
from sh_opt.service import accounts

LAB = json.loads((Path(__file__).resolve().parents[2] / "sh_opt" / "service" / "data"
                  / "lab.json").read_text())

JPEG = b"\xff\xd8\xff\xe0\x00\x10JFIF\x00\x01\x01\x00\x00\x01\x00\x01\x00\x00\xff\xd9"


def png(label: str = "x") -> bytes:
    """A valid PNG whose content depends on ``label``."""
    return synthetic_png(label)


def upload(client: Any, token: str, hunt: int, obj: str, node: str, image: bytes | None = None,
           key: str | None = None, filename: str = "proof.png") -> Any:
    """POST a proof through the in-process client."""
    headers = {"Authorization": f"Bearer {token}"}
    if key:
        headers["Idempotency-Key"] = key
    files = {"image": (filename, image if image is not None else png(f"{hunt}{obj}{node}"),
                       "image/png")}
    return client.post(f"/api/hunts/{hunt}/proofs", data={"object": obj, "node": node},
                       files=files, headers=headers)


def assert_error(resp: Any, status: int, code: str | None = None,
                 field: str | None = None) -> dict[str, Any]:
    """The response is the one error shape with this status (and code, field)."""
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"error"}, body
    assert set(body["error"]) == {"code", "message", "field"}, body
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    if code is not None:
        assert body["error"]["code"] == code, body
    if field is not None:
        assert body["error"]["field"] == field, body
    return body["error"]


def make_token(app, name: str, role: str) -> str:
    """A new API token for ``name`` (created with ``role`` if needed)."""
    with app.state.db.session() as s:
        _, token = accounts.add_token(s, name, role)
    return token


def bearer(token: str) -> dict[str, str]:
    """The Authorization header of a token."""
    return {"Authorization": f"Bearer {token}"}


class LiveServer:
    """``python -m sh_opt serve`` in a subprocess on a free loopback port (bounded waits)."""

    def __init__(self, data_dir: Path, db_url: str | None = None, *extra: str) -> None:
        self.data_dir = Path(data_dir)
        self.db_url = db_url
        self.extra = extra
        self.proc: subprocess.Popen | None = None
        self.port = 0
        self.log = self.data_dir.parent / f"{self.data_dir.name}-server.log"

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def start(self, timeout: float = 60.0) -> LiveServer:
        for attempt in range(3):  # the free port may be taken between probe and bind
            if not (self.port and attempt == 0):  # a restart keeps its port if it can
                self.port = _free_port()
            cmd = [sys.executable, "-m", "sh_opt", "serve", "--data", str(self.data_dir),
                   "--port", str(self.port), "--log-level", "warning", *self.extra]
            if self.db_url:
                cmd += ["--db", self.db_url]
            self.data_dir.mkdir(parents=True, exist_ok=True)
            with open(self.log, "ab") as log:
                self.proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
            deadline = time.monotonic() + timeout
            while time.monotonic() < deadline:
                if self.proc.poll() is not None:
                    break
                try:
                    with urllib.request.urlopen(self.url + "/health", timeout=2) as r:
                        if r.status == 200:
                            return self
                except OSError:
                    time.sleep(0.1)
            self.stop()
        raise RuntimeError(f"the server did not start; its log:\n{self.log.read_text()}")

    def kill(self) -> None:
        """SIGKILL: no shutdown code runs."""
        if self.proc is not None and self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
            self.proc.wait(timeout=30)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.kill()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def make_token_cli(server: LiveServer, name: str, role: str) -> str:
    """A token made with ``sh-opt token add`` against the server's database."""
    cmd = [sys.executable, "-m", "sh_opt", "token", "add", name, "--role", role,
           "--data", str(server.data_dir)]
    if server.db_url:
        cmd += ["--db", server.db_url]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=True)
    return out.stdout.strip()


def make_token_db(server: LiveServer, name: str, role: str) -> str:
    """A token written straight into the server's database (as ``sh-opt token add`` does)."""
    from sh_opt.service.config import Settings
    from sh_opt.service.db import Database

    db = Database(Settings(data_dir=server.data_dir, db_url=server.db_url).url)
    try:
        with db.session() as s:
            _, token = accounts.add_token(s, name, role)
        return token
    finally:
        db.dispose()
