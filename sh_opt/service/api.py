"""The REST API under ``/api`` (JSON, ``Authorization: Bearer TOKEN``); see README.md.

Endpoints are thin: parse, authorise, call :mod:`sh_opt.service.services`, commit, answer.
A write is acknowledged only after its transaction committed.
"""

from __future__ import annotations

import asyncio
from typing import Any, Literal

from fastapi import APIRouter, Body, Depends, Header, Query, Request, Response
from fastapi.responses import FileResponse, JSONResponse
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session
from starlette.concurrency import run_in_threadpool

from . import csrf, fastpath, websession
from . import services as sv
from .deps import api_user, get_session, request_caller, require_role
from .errors import ApiError
from .models import HUNT_STATES, User
from .storage import image_path
from .uploads import read_proof_upload

__all__ = ["router"]

router = APIRouter(prefix="/api")
ADMIN = require_role("admin")
PEOPLE = require_role("admin", "verifier")
JUDGES = require_role("verifier", "admin")


class _Body(BaseModel):
    model_config = ConfigDict(extra="forbid")


class HuntIn(_Body):
    environment: int = Field(description="environment id")
    objects: list[str] = Field(description="object names, each a task of the environment")
    robot: str = Field(description="name of the robot the hunt is assigned to")


class VerdictIn(_Body):
    verdict: Literal["verified", "rejected"]


class TaskIn(_Body):
    object: str
    description: str | None = None


class EnvironmentPatch(_Body):
    strength: float = Field(gt=0, description="Dirichlet prior strength (in finds)")


class FinishIn(_Body):
    travelled: float | None = Field(default=None, ge=0)
    path: list[str] | None = None


class Created(BaseModel):
    id: int


class ProofOut(BaseModel):
    id: int
    state: str
    object: str
    node: str
    hunt: int
    image_sha256: str
    image_type: str
    image_size: int
    created_at: str | None


def _env_dict(s: Session, env: Any) -> dict[str, Any]:
    return {"id": env.id, "name": env.name, "strength": env.strength,
            "objects": sv.environment_objects(s, env),
            "created_at": sv.iso(env.created_at)}


class LoginIn(_Body):
    name: str
    password: str


# ---------------------------------------------------------------------------- who am I
@router.post("/session", tags=["users"])
def login(body: LoginIn, request: Request, response: Response,
          s: Session = Depends(get_session)) -> dict[str, Any]:
    """Log in with a password (JSON only): sets the session and CSRF cookies.

    Rate-limited per (user, client address): 429 after too many failures in a minute.
    Unsafe ``/api`` calls with the cookie then need the header ``X-CSRF-Token`` (the value of
    ``csrf_token`` in this answer).
    """
    user = websession.login(s, request, body.name, body.password)
    websession.start(s, request, response, user)
    s.commit()
    return {"id": user.id, "name": user.name, "role": user.role,
            "csrf_token": csrf.token(request)}


@router.delete("/session", tags=["users"])
def logout(request: Request, response: Response, user: User = Depends(api_user),
           s: Session = Depends(get_session)) -> dict[str, Any]:
    """Log out (session cookie and ``X-CSRF-Token``): the session ends on the server."""
    websession.end(s, request, response)
    s.commit()
    return {"status": "logged out"}


@router.get("/limits", tags=["service"])
def limits(request: Request, user: User = Depends(api_user)) -> dict[str, Any]:
    """The upload limit, so a client can refuse an oversized picture before sending it
    (an oversized upload is answered 413 at once and the connection closed, which a client
    that does not send ``Expect: 100-continue`` may see only as a reset connection)."""
    return {"max_upload_bytes": request.app.state.settings.max_upload_bytes,
            "image_types": ["png", "jpeg"]}


@router.get("/me", tags=["users"])
def me(user: User = Depends(api_user)) -> dict[str, Any]:
    """The user or robot the token belongs to."""
    return {"id": user.id, "name": user.name, "role": user.role}


# ---------------------------------------------------------------------------- environments
@router.post("/environments", status_code=201, response_model=Created, tags=["environments"])
def create_environment(
    instance: dict[str, Any] = Body(..., description="an sh_opt JSON instance"),
    name: str | None = Query(None, description="default: the instance's name"),
    strength: float = Query(2.0, gt=0, description="Dirichlet prior strength (in finds)"),
    user: User = Depends(ADMIN), s: Session = Depends(get_session),
) -> dict[str, Any]:
    """Store an sh_opt instance as an environment (admin)."""
    env = sv.create_environment(s, instance, name=name, strength=strength)
    s.commit()
    return {"id": env.id}


@router.get("/environments", tags=["environments"])
def list_environments(user: User = Depends(api_user),
                      s: Session = Depends(get_session)) -> list[dict[str, Any]]:
    """Every environment (any token)."""
    return [_env_dict(s, e) for e in sv.list_environments(s)]


@router.get("/environments/{env_id}", tags=["environments"])
def get_environment(env_id: int, user: User = Depends(api_user),
                    s: Session = Depends(get_session)) -> dict[str, Any]:
    """One environment: name, strength, objects (any token)."""
    return _env_dict(s, sv.get_environment(s, env_id))


@router.patch("/environments/{env_id}", tags=["environments"])
def patch_environment(env_id: int, body: EnvironmentPatch, user: User = Depends(ADMIN),
                      s: Session = Depends(get_session)) -> dict[str, Any]:
    """Set the environment's prior strength (admin)."""
    env = sv.set_strength(s, env_id, body.strength)
    s.commit()
    return _env_dict(s, env)


@router.get("/environments/{env_id}/instance", tags=["environments"])
def environment_instance(env_id: int, user: User = Depends(api_user),
                         s: Session = Depends(get_session)) -> dict[str, Any]:
    """The environment as an sh_opt instance whose priors are the knowledge base's estimate."""
    return sv.knowledge_instance(s, env_id).to_dict()


@router.get("/environments/{env_id}/knowledge", tags=["environments"])
def environment_knowledge(env_id: int, user: User = Depends(api_user),
                          s: Session = Depends(get_session)) -> dict[str, Any]:
    """The knowledge base: per object its categories, pseudo-counts, verified finds, mean."""
    return sv.knowledge(s, env_id)


@router.post("/environments/{env_id}/tasks", status_code=201, response_model=Created,
             tags=["environments"])
def add_task(env_id: int, body: TaskIn, user: User = Depends(ADMIN),
             s: Session = Depends(get_session)) -> dict[str, Any]:
    """Add a task "find OBJECT and take a picture" (admin); a new object starts uniform."""
    task = sv.add_task(s, env_id, body.object, body.description)
    s.commit()
    return {"id": task.id}


@router.get("/environments/{env_id}/tasks", tags=["environments"])
def list_tasks(env_id: int, user: User = Depends(api_user),
               s: Session = Depends(get_session)) -> list[dict[str, Any]]:
    """The tasks added to an environment (its instance's objects are implicit tasks)."""
    return [{"id": t.id, "object": t.object, "description": t.description}
            for t in sv.list_tasks(s, env_id)]


# ---------------------------------------------------------------------------- hunts
@router.post("/hunts", status_code=201, response_model=Created, tags=["hunts"])
def create_hunt(body: HuntIn, user: User = Depends(ADMIN),
                s: Session = Depends(get_session)) -> dict[str, Any]:
    """Compose a hunt of an environment's tasks and assign it to a robot (admin)."""
    hunt = sv.create_hunt(s, body.environment, body.objects, body.robot)
    s.commit()
    return {"id": hunt.id}


@router.get("/hunts", tags=["hunts"])
def list_hunts(
    robot: str | None = Query(None, description="name of a robot"),
    state: Literal[HUNT_STATES] | None = Query(None),  # type: ignore[valid-type]
    environment: int | None = Query(None),
    user: User = Depends(api_user), s: Session = Depends(get_session),
) -> list[dict[str, Any]]:
    """Hunts, newest first; a robot sees only its own."""
    robot_id = None
    if user.role == "robot":
        if robot is not None and robot != user.name:
            raise ApiError(403, "not_your_hunt", f"{user.name!r} sees only its own hunts")
        robot_id = user.id
    elif robot is not None:
        from .accounts import user_by_name

        r = user_by_name(s, robot)
        if r is None:
            raise ApiError(404, "not_found", f"no robot {robot!r}")
        robot_id = r.id
    return [sv.hunt_dict(h, with_instance=False)
            for h in sv.list_hunts(s, robot_id=robot_id, state=state, environment_id=environment)]


def _hunt_for(s: Session, hunt_id: int, user: User) -> Any:
    hunt = sv.get_hunt(s, hunt_id)
    sv.check_hunt_access(hunt, user)
    return hunt


@router.get("/hunts/{hunt_id}", tags=["hunts"])
async def get_hunt(hunt_id: int, request: Request) -> Response:
    """The hunt with the instance to plan on (its robot, admins, verifiers)."""
    db = request.app.state.db

    def _read(conn: Any) -> str:
        return fastpath.hunt_download(conn, request_caller(conn, request), hunt_id)

    return Response(await db.aread(_read), media_type="application/json")


@router.get("/hunts/{hunt_id}/summary", tags=["hunts"])
def hunt_summary(hunt_id: int, user: User = Depends(api_user),
                 s: Session = Depends(get_session)) -> dict[str, Any]:
    """Proof counts, distance travelled and the offline optimum of the verified finds."""
    return sv.hunt_summary(s, _hunt_for(s, hunt_id, user))


def _robot_or_admin(hunt: Any, user: User) -> None:
    if user.role == "verifier":
        raise ApiError(403, "wrong_role", "only the hunt's robot or an admin changes its state")


@router.post("/hunts/{hunt_id}/start", tags=["hunts"])
def start_hunt(hunt_id: int, user: User = Depends(api_user),
               s: Session = Depends(get_session)) -> dict[str, Any]:
    """``assigned -> running`` (its robot or an admin)."""
    hunt = _hunt_for(s, hunt_id, user)
    _robot_or_admin(hunt, user)
    sv.start_hunt(hunt)
    s.commit()
    return sv.hunt_dict(hunt, with_instance=False)


@router.post("/hunts/{hunt_id}/finish", tags=["hunts"])
def finish_hunt(hunt_id: int, body: FinishIn | None = None, user: User = Depends(api_user),
                s: Session = Depends(get_session)) -> dict[str, Any]:
    """``running -> done`` with the distance travelled and the path (its robot or an admin)."""
    hunt = _hunt_for(s, hunt_id, user)
    _robot_or_admin(hunt, user)
    body = body or FinishIn()
    sv.finish_hunt(s, hunt, body.travelled, body.path)
    s.commit()
    return sv.hunt_dict(hunt, with_instance=False)


@router.post("/hunts/{hunt_id}/abort", tags=["hunts"])
def abort_hunt(hunt_id: int, user: User = Depends(api_user),
               s: Session = Depends(get_session)) -> dict[str, Any]:
    """``assigned | running -> aborted`` (its robot or an admin)."""
    hunt = _hunt_for(s, hunt_id, user)
    _robot_or_admin(hunt, user)
    sv.abort_hunt(hunt)
    s.commit()
    return sv.hunt_dict(hunt, with_instance=False)


_UPLOAD_DOC = {
    "requestBody": {"required": True, "content": {"multipart/form-data": {"schema": {
        "type": "object", "required": ["object", "node", "image"],
        "properties": {"object": {"type": "string"}, "node": {"type": "string"},
                       "image": {"type": "string", "format": "binary",
                                 "description": "PNG or JPEG, at most the size limit"}},
    }}}},
    "responses": {"200": {"description": "a retry with a used Idempotency-Key: the first "
                          "proof, nothing stored"}},
}


@router.post("/hunts/{hunt_id}/proofs", status_code=201, response_model=ProofOut,
             tags=["proofs"], openapi_extra=_UPLOAD_DOC)
async def upload_proof(
    hunt_id: int, request: Request,
    idempotency_key: str | None = Header(None, description="a retry with the same key returns "
                                         "the first proof (200) instead of a second one"),
) -> JSONResponse:
    """Upload a picture as proof that ``object`` was found at ``node`` (the hunt's robot).

    Authorised and checked in one read before the body is read (a retry with a used key is
    answered from that read); the fields are checked before the picture is stored; the
    picture is fsync'd in a worker thread and the row committed by the group commit: the
    answer follows the commit.
    """
    db = request.app.state.db
    settings = request.app.state.settings
    key = idempotency_key

    def _check(conn: Any) -> fastpath.UploadContext:
        return fastpath.upload_context(conn, request_caller(conn, request), hunt_id, key)

    ctx = await db.aread(_check)
    if ctx.first is not None:
        return JSONResponse(ctx.first, status_code=200)
    upload = await read_proof_upload(request, settings.proofs_dir, settings.max_upload_bytes)
    writer = upload.writer
    obj, node = upload.fields.get("object"), upload.fields.get("node")
    try:
        fastpath.validate_fields(ctx, obj, node, writer is not None)
    except ApiError:
        if writer is not None:
            writer.abort()
        raise
    committer = request.app.state.committer
    with committer.incoming():  # a batch being formed may wait a moment for this job
        image = await run_in_threadpool(writer.finish)

    def _write(s: Session) -> tuple[dict[str, Any], bool]:
        return fastpath.insert_proof(s.connection(), ctx, obj, node, image, key)

    # committed (file and folder fsync'd before) before it is acknowledged; queued with no
    # await after the announcement ends, so a batch never waits for a job it already holds
    body, created = await asyncio.wrap_future(committer.submit(_write))
    return JSONResponse(body, status_code=201 if created else 200)


@router.get("/hunts/{hunt_id}/proofs", response_model=list[ProofOut], tags=["proofs"])
def hunt_proofs(hunt_id: int, user: User = Depends(api_user),
                s: Session = Depends(get_session)) -> list[dict[str, Any]]:
    """The proofs of a hunt, in upload order."""
    _hunt_for(s, hunt_id, user)
    return [sv.proof_dict(p) for p in sv.list_proofs(s, hunt_id)]


# ---------------------------------------------------------------------------- proofs
@router.get("/proofs", response_model=list[ProofOut], tags=["proofs"])
def pending_proofs(environment: int | None = Query(None), user: User = Depends(PEOPLE),
                   s: Session = Depends(get_session)) -> list[dict[str, Any]]:
    """Unverified proofs, oldest first: the verifiers' queue."""
    return [sv.proof_dict(p) for p in sv.pending_proofs(s, environment)]


@router.get("/proofs/{proof_id}", response_model=ProofOut, tags=["proofs"])
def get_proof(proof_id: int, user: User = Depends(api_user),
              s: Session = Depends(get_session)) -> dict[str, Any]:
    """One proof: its state, object, node and hunt."""
    proof = sv.get_proof(s, proof_id)
    sv.check_proof_access(proof, user)
    return sv.proof_dict(proof)


@router.get("/proofs/{proof_id}/image", tags=["proofs"], response_class=FileResponse)
def proof_image(proof_id: int, request: Request, user: User = Depends(api_user),
                s: Session = Depends(get_session)) -> FileResponse:
    """The picture of a proof (PNG or JPEG)."""
    proof = sv.get_proof(s, proof_id)
    sv.check_proof_access(proof, user)
    path = image_path(request.app.state.settings.proofs_dir, proof.image_sha256,
                      proof.image_type)
    return FileResponse(path, media_type=f"image/{proof.image_type}",
                        headers={"X-Content-Type-Options": "nosniff"})


@router.post("/proofs/{proof_id}/verdict", response_model=ProofOut, tags=["proofs"])
def verdict(proof_id: int, body: VerdictIn, user: User = Depends(JUDGES),
            s: Session = Depends(get_session)) -> dict[str, Any]:
    """Verify or reject a proof (verifier or admin); written to the audit log."""
    proof = sv.set_verdict(s, proof_id, user, body.verdict)
    s.commit()
    return sv.proof_dict(proof)


@router.get("/proofs/{proof_id}/verdicts", tags=["proofs"])
def verdicts(proof_id: int, user: User = Depends(PEOPLE),
             s: Session = Depends(get_session)) -> list[dict[str, Any]]:
    """The audit log of a proof: who moved it from which state to which, when."""
    sv.get_proof(s, proof_id)
    return sv.list_verdicts(s, proof_id)
