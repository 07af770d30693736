"""The robot client's kept-alive connection, against a small standard-library HTTP server."""

from __future__ import annotations

import http.server
import json
import threading
from collections.abc import Iterator

import pytest

import sh_opt.client as client_module
from sh_opt.client import Client, ClientError


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self) -> None:
        super().__init__(("127.0.0.1", 0), _Handler)
        self.connections = 0
        self.requests: list[tuple[str, str]] = []
        self.close_after_answer = False  # drop the connection silently after each answer
        self.closed = threading.Semaphore(0)  # released when a connection has been closed

    def shutdown_request(self, request) -> None:
        super().shutdown_request(request)
        self.closed.release()


class _Handler(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server: _Server

    def setup(self) -> None:
        super().setup()
        self.server.connections += 1

    def log_message(self, *args) -> None:
        pass

    def _answer(self) -> None:
        n = int(self.headers.get("Content-Length") or 0)
        if n:
            self.rfile.read(n)
        self.server.requests.append((self.command, self.path))
        body = json.dumps({"n": len(self.server.requests)}).encode()
        self.send_response(200)
        self.send_header("Content-Type", "application/json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)
        if self.server.close_after_answer:  # as a server ending an idle connection would
            self.close_connection = True

    do_GET = do_POST = _answer


@pytest.fixture
def server() -> Iterator[_Server]:
    srv = _Server()
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv
    srv.shutdown()
    srv.server_close()


def _url(srv: _Server) -> str:
    return f"http://127.0.0.1:{srv.server_address[1]}"


def test_requests_share_one_kept_alive_connection(server):
    """Ten requests of one client open one TCP connection; with keep_alive=False, ten."""
    c = Client(_url(server), "tok")
    for _ in range(10):
        c.get("/x")
    assert server.connections == 1
    c.close()
    c2 = Client(_url(server), "tok", keep_alive=False)
    for _ in range(10):
        c2.get("/x")
    assert server.connections == 11


def test_a_connection_the_server_closed_is_replaced(server):
    """The server drops the connection after each answer: the idle check sees it and the next
    request goes on a new connection, each sent exactly once."""
    server.close_after_answer = True
    c = Client(_url(server), "tok", retries=0)
    got = []
    for _ in range(3):
        got.append(c.get("/x")["n"])
        assert server.closed.acquire(timeout=10)  # the server has closed it before the next
    assert got == [1, 2, 3]
    c.post("/y", {})
    assert server.requests == [("GET", "/x")] * 3 + [("POST", "/y")]
    assert server.connections == 4


def test_a_stale_connection_resends_reads_but_not_unkeyed_writes(server, monkeypatch):
    """If the idle check misses a dropped connection, a GET is sent again once on a new one
    (so it arrives once); a plain POST is not resent: it is reported unreachable, never
    sent twice."""
    server.close_after_answer = True
    monkeypatch.setattr(client_module, "_dropped", lambda conn: False)
    c = Client(_url(server), "tok", retries=0)
    c.get("/x")
    assert server.closed.acquire(timeout=10)
    assert c.get("/x")["n"] == 2
    assert server.closed.acquire(timeout=10)
    with pytest.raises(ClientError) as err:
        c.post("/y", {})
    assert err.value.status == 0 and err.value.code == "unreachable"
    assert server.requests == [("GET", "/x"), ("GET", "/x")]


def test_an_unkeyed_write_after_a_pause_takes_a_new_connection(server, monkeypatch):
    """A POST sent once (start, finish, abort) does not reuse a connection idle for longer
    than KEEP_IDLE_S, which the server may be closing just then; a GET does."""
    c = Client(_url(server), "tok")
    c.get("/x")
    c.post("/y", {})
    assert server.connections == 1
    monkeypatch.setattr(client_module, "KEEP_IDLE_S", 0.0)
    c.get("/x")
    assert server.connections == 1
    c.post("/y", {})
    assert server.connections == 2


def test_client_repr_never_shows_the_token():
    """The token is kept private (logs and tracebacks show the URL only)."""
    c = Client("http://127.0.0.1:9", "sho_secret")
    assert "sho_secret" not in repr(c) and "sho_secret" not in str(vars(c).get("url"))
