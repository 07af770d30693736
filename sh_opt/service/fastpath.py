"""The hot paths of the service in SQLAlchemy Core: who a token is, a proof upload, a download.

A robot's proof upload and its hunt download are the requests that come in bulk; through the
ORM each cost a dozen objects and several lazy loads (about 9 ms of CPU per upload in all).
Here each is a few compiled, parametrised Core statements on one connection — the same
tables and rules as :mod:`sh_opt.service.services` (which the rest of the API and the pages
use), stated once for these paths:

* :func:`caller_by_token` — the live token's user by the SHA-256 of the token (a unique
  index; see :mod:`sh_opt.service.security` for why a fast hash is right for 256-bit tokens);
* :func:`upload_context` — the hunt, the access rule (a robot only its own hunts; only a
  robot uploads) and the proof already stored under the ``Idempotency-Key``, in one read;
* :func:`validate_fields` — the object is one of the hunt's, the node one of its instance;
* :func:`insert_proof` — the group commit's job: refuse a closed hunt (409), start an
  assigned one, insert the row (``ON CONFLICT DO NOTHING`` on the robot's key, so a parallel
  retry yields the first proof, not an error);
* :func:`hunt_download` — the hunt as ``GET /api/hunts/{id}`` answers it, the stored instance
  JSON spliced in as it is.

Every statement binds its values (no SQL is formatted from input).
"""

from __future__ import annotations

import json
from collections import OrderedDict
from dataclasses import dataclass
from threading import Lock
from typing import Any

from sqlalchemy import bindparam, select, update
from sqlalchemy.engine import Connection

from .errors import ApiError
from .models import ApiToken, Hunt, Proof, User, utcnow
from .security import token_hash
from .storage import StoredImage

__all__ = ["Caller", "UploadContext", "caller_by_token", "upload_context", "validate_fields",
           "insert_proof", "hunt_download", "proof_row_dict"]

_T, _U, _H, _P = ApiToken.__table__, User.__table__, Hunt.__table__, Proof.__table__

_BY_TOKEN = (select(_U.c.id, _U.c.name, _U.c.role)
             .select_from(_T.join(_U, _U.c.id == _T.c.user_id))
             .where(_T.c.token_sha256 == bindparam("digest"), _T.c.revoked_at.is_(None)))
_HUNT = select(_H.c.id, _H.c.robot_id, _H.c.state, _H.c.objects, _H.c.created_at).where(
    _H.c.id == bindparam("hunt"))
_HUNT_INSTANCE = select(_H.c.instance_json).where(_H.c.id == bindparam("hunt"))
_HUNT_STATE = select(_H.c.state).where(_H.c.id == bindparam("hunt"))
_BY_KEY = select(_P).where(_P.c.robot_id == bindparam("robot"),
                           _P.c.idempotency_key == bindparam("key"))
_START = (update(_H).where(_H.c.id == bindparam("hunt"), _H.c.state == "assigned")
          .values(state="running", started_at=bindparam("now")))
_DOWNLOAD = (select(_H.c.id, _H.c.state, _H.c.environment_id, _H.c.robot_id,
                    _U.c.name.label("robot_name"), _H.c.objects, _H.c.created_at,
                    _H.c.started_at, _H.c.finished_at, _H.c.travelled, _H.c.path,
                    _H.c.instance_json)
             .select_from(_H.join(_U, _U.c.id == _H.c.robot_id))
             .where(_H.c.id == bindparam("hunt")))


@dataclass(frozen=True, slots=True)
class Caller:
    """Who sent a request: the user's id, name and role."""

    id: int
    name: str
    role: str


@dataclass(frozen=True, slots=True)
class UploadContext:
    """What an upload needs before its body is read: the robot, the hunt, a first proof."""

    robot: Caller
    hunt_id: int
    objects: tuple[str, ...]
    nodes: frozenset[str]
    first: dict[str, Any] | None


def caller_by_token(conn: Connection, token: str) -> Caller | None:
    """The user a live (not revoked) token belongs to, found by the token's SHA-256."""
    row = conn.execute(_BY_TOKEN, {"digest": token_hash(token)}).first()
    return None if row is None else Caller(row.id, row.name, row.role)


def _check_access(hunt_id: int, robot_id: int, user: Caller) -> None:
    if user.role == "robot" and robot_id != user.id:  # the rule of services.check_hunt_access
        raise ApiError(403, "not_your_hunt", f"hunt {hunt_id} is not assigned to {user.name!r}")


def proof_row_dict(row: Any) -> dict[str, Any]:
    """A ``proofs`` row as the REST API shows it (:func:`services.proof_dict`)."""
    from .services import proof_dict

    return proof_dict(row)


class _NodeCache:
    """Node names of each hunt's instance, least recently used out.

    A hunt's instance never changes once the hunt is composed, so the names are read once.
    The key is the database, the hunt's id and its creation time, so another database (or
    one made anew at the same place) never sees another's hunts.
    """

    def __init__(self, size: int = 1024) -> None:
        self._nodes: OrderedDict[tuple, frozenset[str]] = OrderedDict()
        self._size = size
        self._lock = Lock()

    def get(self, conn: Connection, hunt: Any) -> frozenset[str]:
        key = (str(conn.engine.url), hunt.id, hunt.created_at)
        with self._lock:
            nodes = self._nodes.get(key)
            if nodes is not None:
                self._nodes.move_to_end(key)
                return nodes
        text = conn.execute(_HUNT_INSTANCE, {"hunt": hunt.id}).scalar_one()
        nodes = frozenset(json.loads(text)["nodes"])
        with self._lock:
            self._nodes[key] = nodes
            if len(self._nodes) > self._size:
                self._nodes.popitem(last=False)
        return nodes


_NODES = _NodeCache()


def upload_context(conn: Connection, user: Caller, hunt_id: int,
                   key: str | None) -> UploadContext:
    """Check that ``user`` may upload to ``hunt_id``; find the proof stored under ``key``.

    Raises
    ------
    ApiError
        404 no such hunt; 403 ``not_your_hunt`` (another robot's hunt) or ``wrong_role`` (not
        a robot); 422 an ``Idempotency-Key`` longer than 200 characters.
    """
    hunt = conn.execute(_HUNT, {"hunt": hunt_id}).first()
    if hunt is None:
        raise ApiError(404, "not_found", f"no hunt {hunt_id}")
    _check_access(hunt_id, hunt.robot_id, user)
    if user.role != "robot":
        raise ApiError(403, "wrong_role", "only the hunt's robot uploads proofs")
    if key is not None and len(key) > 200:
        raise ApiError(422, "invalid_idempotency_key", "Idempotency-Key longer than 200",
                       field="Idempotency-Key")
    first = None
    if key:
        row = conn.execute(_BY_KEY, {"robot": user.id, "key": key}).first()
        first = None if row is None else proof_row_dict(row)
    return UploadContext(user, hunt_id, tuple(hunt.objects), _NODES.get(conn, hunt), first)


def validate_fields(ctx: UploadContext, obj: Any, node: Any, has_image: bool) -> None:
    """The upload's ``object``, ``node`` and image are all there and known to the hunt (422)."""
    if not isinstance(obj, str) or not obj:
        raise ApiError(422, "invalid_body", "missing field 'object'", field="object")
    if not isinstance(node, str) or not node:
        raise ApiError(422, "invalid_body", "missing field 'node'", field="node")
    if obj not in ctx.objects:
        raise ApiError(422, "unknown_object", f"unknown object {obj!r}: hunt {ctx.hunt_id} "
                       f"looks for {', '.join(map(repr, ctx.objects))}", field="object")
    if node not in ctx.nodes:
        raise ApiError(422, "unknown_node", f"unknown node {node!r} in hunt {ctx.hunt_id}",
                       field="node")
    if not has_image:
        raise ApiError(422, "invalid_body", "missing file 'image'", field="image")


def _insert(dialect: str) -> Any:
    if dialect == "postgresql":
        from sqlalchemy.dialects.postgresql import insert
    else:
        from sqlalchemy.dialects.sqlite import insert
    return (insert(_P).on_conflict_do_nothing(index_elements=["robot_id", "idempotency_key"])
            .returning(_P.c.id))


_INSERTS: dict[str, Any] = {}


def insert_proof(conn: Connection, ctx: UploadContext, obj: str, node: str,
                 image: StoredImage, key: str | None) -> tuple[dict[str, Any], bool]:
    """Record the proof (``unverified``) in the caller's write transaction.

    The first proof of an ``assigned`` hunt starts it. Returns ``(proof, created)``: with a
    key this robot used already (a retry racing its first try), the first proof and
    ``False``, and nothing is written.

    Raises
    ------
    ApiError
        409 ``hunt_closed`` for a hunt that is done or aborted.
    """
    state = conn.execute(_HUNT_STATE, {"hunt": ctx.hunt_id}).scalar_one()
    if state in ("done", "aborted"):
        raise ApiError(409, "hunt_closed",
                       f"hunt {ctx.hunt_id} is {state}; it takes no proofs")
    now = utcnow()
    if state == "assigned":
        conn.execute(_START, {"hunt": ctx.hunt_id, "now": now})
    dialect = conn.dialect.name
    stmt = _INSERTS.get(dialect)
    if stmt is None:
        stmt = _INSERTS[dialect] = _insert(dialect)
    values = {"hunt_id": ctx.hunt_id, "robot_id": ctx.robot.id, "object": obj, "node": node,
              "image_sha256": image.sha256, "image_type": image.type,
              "image_size": image.size, "state": "unverified",
              "idempotency_key": key or None, "created_at": now}
    new_id = conn.execute(stmt, values).scalar()
    if new_id is None:  # the key was used: the first proof, as it is now
        row = conn.execute(_BY_KEY, {"robot": ctx.robot.id, "key": key}).first()
        return proof_row_dict(row), False
    return proof_row_dict(_Row(id=new_id, **values)), True


class _Row:
    """Attribute access to the values just inserted (what :func:`proof_row_dict` reads)."""

    def __init__(self, **values: Any) -> None:
        self.__dict__.update(values)


def hunt_download(conn: Connection, user: Caller, hunt_id: int) -> str:
    """The JSON text of ``GET /api/hunts/{id}``: the hunt and the instance to plan on.

    Raises
    ------
    ApiError
        404 no such hunt; 403 another robot's hunt.
    """
    from .services import hunt_fields

    row = conn.execute(_DOWNLOAD, {"hunt": hunt_id}).first()
    if row is None:
        raise ApiError(404, "not_found", f"no hunt {hunt_id}")
    _check_access(hunt_id, row.robot_id, user)
    head = json.dumps(hunt_fields(row, row.robot_name))
    # the stored instance JSON is spliced in as it is: no parse and re-encode per download
    return head[:-1] + ', "instance": ' + row.instance_json + "}"
