"""The robot side of the hunt service: download a hunt, drive a policy, upload proofs.

>>> from sh_opt.client import synthetic_png
>>> synthetic_png("mug").startswith(b"\\x89PNG")
True

:class:`Client` speaks the REST API of ``sh-opt serve`` with the standard library only
(``http.client``, one kept-alive connection per thread), so a robot needs sh_opt's core and
nothing of the ``service`` extra. Proxies from the environment are not used: a robot talks to
its server directly. Reads are
retried on connection errors, timeouts, 429 and 502-504 (exponential back-off, ``Retry-After``
honoured); a proof upload is retried the same way with one ``Idempotency-Key`` for all its
tries, so the server stores it once however often the answer was lost. Other writes (start,
finish, abort) are sent once.

:func:`run_simulated_hunt` is the simulated robot of ``sh-opt robot``: it samples a true
arrangement from the hunt's instance (seeded), walks a stepping session
(:func:`sh_opt.start`) with any registered policy, and uploads a synthetic PNG for every
object it finds, at the node where it saw it.
"""

from __future__ import annotations

import hashlib
import http.client
import inspect
import json
import secrets
import select
import struct
import threading
import time
import urllib.parse
import zlib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ShOptError

__all__ = ["Client", "ClientError", "RobotRun", "run_simulated_hunt", "synthetic_png",
           "proof_key"]

RETRY_STATUS = frozenset({429, 502, 503, 504})

KEEP_IDLE_S = 2.0
"""A write that is sent once (start, finish, abort) reuses a connection idle at most this long."""


class ClientError(ShOptError):
    """The server refused a request (or could not be reached after every retry).

    Attributes
    ----------
    status
        HTTP status (0 when the server could not be reached).
    code, message, field
        The server's error body ``{"error": {"code", "message", "field"}}``.
    """

    def __init__(self, status: int, code: str, message: str, field: str | None = None) -> None:
        self.status, self.code, self.message, self.field = status, code, message, field
        where = f" (field {field!r})" if field else ""
        super().__init__(f"HTTP {status} {code}: {message}{where}" if status else message)


def synthetic_png(label: str, size: int = 8) -> bytes:
    """A tiny valid PNG (``size`` x ``size``, RGB), its colour derived from ``label``.

    Made with ``zlib`` and ``struct`` only; different labels give different files (and so
    different content hashes on the server).
    """
    rgb = hashlib.sha256(label.encode()).digest()[:3]
    raw = b"".join(b"\x00" + rgb * size for _ in range(size))  # filter byte 0 per row

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    header = struct.pack(">IIBBBBB", size, size, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def _dropped(conn: http.client.HTTPConnection) -> bool:
    """Whether a kept-alive connection was closed by the server (readable while idle = EOF)."""
    sock = conn.sock
    if sock is None:
        return True
    try:
        readable, _, _ = select.select([sock], [], [], 0)
    except (OSError, ValueError):
        return True
    return bool(readable)


def proof_key(hunt_id: int, obj: str) -> str:
    """The Idempotency-Key of the proof of ``obj`` in hunt ``hunt_id`` (one proof per object).

    Stable across tries and across a restarted robot, so a re-run of the same hunt gets the
    proofs already stored back instead of duplicating them.
    """
    return f"hunt-{hunt_id}-" + hashlib.sha256(obj.encode()).hexdigest()[:32]


def _multipart(fields: Mapping[str, str], file_field: str, filename: str, content: bytes,
               content_type: str) -> tuple[bytes, str]:
    boundary = "sh-opt-" + secrets.token_hex(12)
    parts = []
    for name, value in fields.items():
        parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{name}"\r\n\r\n'
                     .encode() + value.encode() + b"\r\n")
    parts.append(f'--{boundary}\r\nContent-Disposition: form-data; name="{file_field}"; '
                 f'filename="{filename}"\r\nContent-Type: {content_type}\r\n\r\n'.encode()
                 + content + b"\r\n")
    parts.append(f"--{boundary}--\r\n".encode())
    return b"".join(parts), f"multipart/form-data; boundary={boundary}"


class Client:
    """A client of the hunt service.

    Parameters
    ----------
    url
        Base URL, e.g. ``http://127.0.0.1:8000``.
    token
        The API token (``sh-opt token add NAME --role robot``).
    timeout
        Seconds per request.
    retries
        Extra tries of a retried request.
    backoff
        First wait between tries (doubled each time, at most 5 s).
    keep_alive
        Keep one HTTP/1.1 connection per thread open between requests (as browsers and
        HTTP libraries do): no TCP handshake per request, for the robot and the server.
        ``False`` opens a new connection for every request.
    """

    def __init__(self, url: str, token: str, *, timeout: float = 30.0, retries: int = 5,
                 backoff: float = 0.2, sleep: Callable[[float], None] = time.sleep,
                 keep_alive: bool = True) -> None:
        if not url.startswith(("http://", "https://")):
            raise ValueError(f"server URL must start with http:// or https://, got {url!r}")
        self.url = url.rstrip("/")
        parts = urllib.parse.urlsplit(self.url)
        self._https = parts.scheme == "https"
        self._host = parts.hostname or ""
        if not self._host:
            raise ValueError(f"server URL has no host: {url!r}")
        try:
            self._port = parts.port
        except ValueError as exc:  # not a number, or out of range
            raise ValueError(f"server URL {url!r}: {exc}") from None
        self._base = parts.path.rstrip("/")
        self._local = threading.local()
        self.keep_alive = keep_alive
        self._token = token
        self.timeout = timeout
        self.retries = retries
        self.backoff = backoff
        self._sleep = sleep
        self._limit: int | None = None

    def __repr__(self) -> str:  # never show the token
        return f"Client({self.url!r})"

    # ------------------------------------------------------------------ transport
    def _connection(self, fresh: bool = False) -> tuple[http.client.HTTPConnection, bool]:
        """This thread's connection to the server and whether it was used before."""
        conn = getattr(self._local, "conn", None)
        if conn is not None and (fresh or _dropped(conn)):
            conn.close()
            conn = None
        if conn is None:
            cls = http.client.HTTPSConnection if self._https else http.client.HTTPConnection
            conn = cls(self._host, self._port, timeout=self.timeout)
            self._local.conn = conn
            return conn, False
        return conn, True

    def _send(self, method: str, path: str, data: bytes | None,
              headers: Mapping[str, str], resend: bool) -> tuple[int, Mapping[str, str], bytes]:
        """One HTTP exchange on the kept-alive connection: ``(status, headers, body)``.

        A kept connection the server closed meanwhile (it ends idle ones after a few seconds)
        fails before any answer; the request then goes again once on a new connection if
        ``resend`` (reads, and uploads, which carry their Idempotency-Key).
        """
        for attempt in range(2):
            # a write that must not go twice takes a new connection after a pause: the server
            # may be closing the idle one just now (uvicorn does after 5 s)
            idle = time.monotonic() - getattr(self._local, "used_at", 0.0)
            fresh = not self.keep_alive or (not resend and idle > KEEP_IDLE_S)
            conn, reused = self._connection(fresh=fresh)
            try:
                conn.request(method, self._base + path, body=data, headers=dict(headers))
                resp = conn.getresponse()
                body = resp.read()
            except (http.client.RemoteDisconnected, ConnectionResetError, BrokenPipeError):
                conn.close()
                if reused and resend and attempt == 0:
                    continue
                raise
            except BaseException:
                conn.close()
                raise
            if resp.will_close or not self.keep_alive:
                conn.close()
            self._local.used_at = time.monotonic()
            return resp.status, resp.headers, body
        raise AssertionError("unreachable")

    def request(self, method: str, path: str, *, body: Any = None, data: bytes | None = None,
                content_type: str | None = None, headers: Mapping[str, str] | None = None,
                retry: bool | None = None) -> tuple[int, Any]:
        """Send one request (retried if ``retry``, default for GET); return (status, JSON)."""
        hdrs = {"Authorization": f"Bearer {self._token}", "Accept": "application/json"}
        hdrs.update(headers or {})
        if body is not None:
            data = json.dumps(body).encode()
            content_type = "application/json"
        if content_type:
            hdrs["Content-Type"] = content_type
        retry = (method == "GET") if retry is None else retry
        wait = self.backoff
        last: ClientError | None = None
        for attempt in range(self.retries + 1 if retry else 1):
            if attempt:
                self._sleep(wait)
                wait = min(wait * 2, 5.0)
            try:
                status, resp_headers, raw = self._send(method, path, data, hdrs, retry)
            except (TimeoutError, ConnectionError, OSError, http.client.HTTPException) as exc:
                last = ClientError(0, "unreachable", f"cannot reach {self.url}: {exc}")
                continue
            if status < 400:
                return status, (json.loads(raw) if raw else None)
            err = self._error(status, raw)
            if status in RETRY_STATUS and retry:
                after = resp_headers.get("Retry-After")
                if after and after.isdigit():
                    wait = max(wait, float(after))
                last = err
                continue
            raise err
        assert last is not None
        raise last

    @staticmethod
    def _error(status: int, raw: bytes) -> ClientError:
        try:
            err = json.loads(raw or b"{}").get("error") or {}
        except (ValueError, AttributeError):
            err = {}
        reason = http.client.responses.get(status, "error")
        return ClientError(status, err.get("code", "http_error"), err.get("message", reason),
                           err.get("field"))

    def close(self) -> None:
        """Close this thread's kept-alive connection (the next request opens a new one)."""
        conn = getattr(self._local, "conn", None)
        if conn is not None:
            conn.close()
            self._local.conn = None

    def get(self, path: str) -> Any:
        """GET ``path`` (JSON)."""
        return self.request("GET", path)[1]

    def post(self, path: str, body: Any = None) -> Any:
        """POST a JSON body to ``path`` (sent once)."""
        return self.request("POST", path, body=body if body is not None else {})[1]

    # ------------------------------------------------------------------ API
    def me(self) -> dict[str, Any]:
        """Who the token belongs to."""
        return self.get("/api/me")

    def hunts(self, state: str | None = None) -> list[dict[str, Any]]:
        """This robot's hunts (all hunts for people), newest first."""
        q = f"?state={urllib.parse.quote(state)}" if state else ""
        return self.get(f"/api/hunts{q}")

    def hunt(self, hunt_id: int) -> dict[str, Any]:
        """Download a hunt (with the instance to plan on, under ``"instance"``)."""
        return self.get(f"/api/hunts/{int(hunt_id)}")

    def start_hunt(self, hunt_id: int) -> dict[str, Any]:
        """``assigned -> running``."""
        return self.post(f"/api/hunts/{int(hunt_id)}/start")

    def finish_hunt(self, hunt_id: int, travelled: float | None = None,
                    path: list[str] | None = None) -> dict[str, Any]:
        """``running -> done``, reporting the distance travelled and the path."""
        return self.post(f"/api/hunts/{int(hunt_id)}/finish",
                         {"travelled": travelled, "path": path})

    def abort_hunt(self, hunt_id: int) -> dict[str, Any]:
        """``assigned | running -> aborted``."""
        return self.post(f"/api/hunts/{int(hunt_id)}/abort")

    def upload_proof(self, hunt_id: int, obj: str, node: str, image: bytes, *,
                     key: str | None = None, content_type: str = "image/png") -> dict[str, Any]:
        """Upload a picture as proof; retried with one Idempotency-Key (default: a new one).

        Returns the server's proof ``{"id", "state", "object", "node", "hunt", ...}``.
        """
        key = key or secrets.token_urlsafe(16)
        if len(image) > 1024 * 1024:  # the server closes on an oversized body: check first
            if self._limit is None:
                self._limit = int(self.get("/api/limits")["max_upload_bytes"])
            if len(image) > self._limit:
                raise ClientError(413, "image_too_large", f"the image ({len(image)} bytes) is "
                                  f"larger than the server's limit of {self._limit} bytes",
                                  "image")
        data, ctype = _multipart({"object": obj, "node": node}, "image", "proof.png", image,
                                 content_type)
        return self.request("POST", f"/api/hunts/{int(hunt_id)}/proofs", data=data,
                            content_type=ctype, headers={"Idempotency-Key": key},
                            retry=True)[1]

    def proof(self, proof_id: int) -> dict[str, Any]:
        """One proof (its state: ``unverified``, ``verified`` or ``rejected``)."""
        return self.get(f"/api/proofs/{int(proof_id)}")

    def wait_verdicts(self, proof_ids: Iterable[int], timeout: float = 60.0,
                      interval: float = 1.0) -> dict[int, str]:
        """Poll until every proof is judged or ``timeout`` passes; ``{id: state}``."""
        ids = list(proof_ids)
        deadline = time.monotonic() + timeout
        while True:
            states = {i: self.proof(i)["state"] for i in ids}
            if all(st != "unverified" for st in states.values()) or time.monotonic() > deadline:
                return states
            self._sleep(interval)


@dataclass
class RobotRun:
    """What a simulated robot did in one hunt."""

    hunt: int
    policy: str
    seed: int | None
    arrangement: dict[str, str]
    path: list[str] = field(default_factory=list)
    travelled: float = 0.0
    proofs: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """Plain structure (the JSON of ``sh-opt robot --json``)."""
        return {"hunt": self.hunt, "policy": self.policy, "seed": self.seed,
                "arrangement": self.arrangement, "path": self.path,
                "travelled": self.travelled, "proofs": self.proofs}


def _start_session(inst: Any, policy: str, movement: str, rng: np.random.Generator) -> Any:
    from .session import start

    if "rng" in inspect.signature(start).parameters:  # seeded policies, once core passes it on
        return start(inst, policy, movement, rng=rng)
    return start(inst, policy, movement)


def run_simulated_hunt(client: Client, hunt_id: int, policy: str = "proximity", *,
                       seed: int | None = None, movement: str = "direct",
                       world: Any = None, finish: bool = True) -> RobotRun:
    """Run one hunt as a simulated robot against the server (stages C-G of the paper).

    Downloads the hunt, samples where each object really is from the hunt's instance
    (``numpy.random.default_rng(seed)``), starts it, walks a stepping session driven by
    ``policy``: at every node it sees the objects whose true placement contains the node and
    uploads one synthetic PNG per object found (``Idempotency-Key`` from :func:`proof_key`),
    then finishes the hunt with the distance travelled and the path.

    ``world`` (an :class:`sh_opt.Instance` on the same map) is where the objects really are
    drawn from instead of the hunt's instance: the world differs from the robot's belief, as
    when the knowledge base is still learning. Every object of the hunt must be in it. If the
    world puts an object where the hunt's instance gives it probability zero, the belief
    meets a contradiction: the hunt is aborted and :class:`ClientError` raised.
    """
    from .instance import Instance

    data = client.hunt(hunt_id)
    inst = Instance.from_dict(data["instance"])
    rng = np.random.default_rng(seed)
    truth: dict[str, frozenset[int]] = {}
    source = inst if world is None else world
    for name in (o.name for o in inst.objects):
        if name not in source.object_index:
            raise ValueError(f"object {name!r} of hunt {hunt_id} is not in the world instance")
        obj = source.objects[source.object_index[name]]
        p = np.array([pl.prob for pl in obj.placements])
        j = int(rng.choice(len(p), p=p / p.sum()))
        nodes = [source.nodes[i] for i in obj.placements[j].nodes]
        unknown = [v for v in nodes if v not in inst.node_index]
        if unknown:
            raise ValueError(f"world node {unknown[0]!r} is not a node of hunt {hunt_id}")
        truth[name] = frozenset(inst.node_index[v] for v in nodes)
    run = RobotRun(hunt_id, policy, seed,
                   {o: ",".join(inst.nodes[i] for i in sorted(ns)) for o, ns in truth.items()})
    if data["state"] == "assigned":
        client.start_hunt(hunt_id)
    from .errors import ObservationError

    session = _start_session(inst, policy, movement, rng)
    found: set[str] = set()
    node = session.next_node()
    while node is not None:
        v = inst.node_index[node]
        seen = [o for o, ns in truth.items() if v in ns and o not in found]
        try:
            session.observe(node, seen)
        except ObservationError as exc:  # the world has an object where the plan says never
            client.abort_hunt(hunt_id)
            raise ClientError(0, "world_disagrees",
                              f"hunt {hunt_id} aborted: the world contradicts the hunt's "
                              f"instance ({exc}); give such places a positive prior") from None
        for o in seen:
            found.add(o)
            proof = client.upload_proof(hunt_id, o, node, synthetic_png(f"{hunt_id}/{o}/{node}"),
                                        key=proof_key(hunt_id, o))
            run.proofs.append(proof)
        node = session.next_node()
    run.path = [inst.nodes[i] for i in session.path]
    run.travelled = float(session.travelled)
    if finish:
        client.finish_hunt(hunt_id, run.travelled, run.path)
    return run
