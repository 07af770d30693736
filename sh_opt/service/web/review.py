"""Review proofs: the picture, object, node, robot and time; approve or reject; the audit trail."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Form, Request
from fastapi.responses import FileResponse, HTMLResponse, RedirectResponse, Response
from sqlalchemy import select
from sqlalchemy.orm import Session

from ..errors import ApiError
from ..models import Proof
from .access import CSRF, DB, Reader
from .render import PageError, as_page, render

router = APIRouter(include_in_schema=False)

VERDICTS = ("verified", "rejected")


def get_proof(s: Session, proof_id: int) -> Proof:
    """The proof ``proof_id`` or a 404 page."""
    from .. import services

    return as_page(services.get_proof, s, proof_id)


def audit_trail(s: Session, proof_id: int) -> list[dict[str, Any]]:
    """The verdicts given on a proof, oldest first (``user``, ``from``, ``to``, ``at``)."""
    from .. import services

    return services.list_verdicts(s, proof_id)


@router.get("/proofs", response_class=HTMLResponse)
def proofs(request: Request, user: Reader, s: DB) -> Response:
    """Proofs awaiting a verdict (oldest first) and the latest judged ones."""
    from .. import services

    judged = list(
        s.scalars(select(Proof).where(Proof.state != "unverified").order_by(Proof.id.desc())
                  .limit(20))
    )
    return render(
        request, "proofs.html", user, s, pending=services.pending_proofs(s), judged=judged
    )


@router.get("/proofs/{proof_id}", response_class=HTMLResponse)
def proof(request: Request, proof_id: int, user: Reader, s: DB) -> Response:
    """One proof with its picture, its verdict buttons and its audit trail."""
    p = get_proof(s, proof_id)
    return render(
        request, "proof.html", user, s, proof=p, trail=audit_trail(s, p.id),
        can_judge=user.role in ("admin", "verifier"), next_pending=next_pending(s, p.id),
    )


def next_pending(s: Session, after: int) -> int | None:
    """The id of the next proof awaiting a verdict (after ``after``, else the oldest)."""
    ids = list(s.scalars(select(Proof.id).where(Proof.state == "unverified", Proof.id != after)
                         .order_by(Proof.id)))
    later = [i for i in ids if i > after]
    return (later or ids or [None])[0]


@router.get("/proofs/{proof_id}/image")
def proof_image(request: Request, proof_id: int, user: Reader, s: DB) -> Response:
    """The stored picture (its content type from the server's own check, never the client's)."""
    from ..storage import image_path

    p = get_proof(s, proof_id)
    path = image_path(request.app.state.settings.proofs_dir, p.image_sha256, p.image_type)
    if not path.is_file():
        raise PageError(404, f"the picture of proof {p.id} is not in the store")
    media = {"png": "image/png", "jpeg": "image/jpeg"}[p.image_type]
    return FileResponse(
        path, media_type=media,
        headers={"Cache-Control": "private, max-age=3600", "X-Content-Type-Options": "nosniff"},
    )


@router.post("/proofs/{proof_id}/verdict", dependencies=CSRF)
def verdict(
    request: Request,
    proof_id: int,
    user: Reader,
    s: DB,
    verdict: Annotated[str, Form()] = "",
) -> Response:
    """Approve (``verified``) or reject a proof; the backend writes the audit row."""
    from .. import services

    p = get_proof(s, proof_id)
    if verdict not in VERDICTS:
        raise PageError(422, f"verdict must be one of {', '.join(VERDICTS)}, got {verdict!r}")
    try:
        services.set_verdict(s, p.id, user, verdict)
    except ApiError as exc:
        return render(
            request, "proof.html", user, s, status=exc.status, proof=p, trail=audit_trail(s, p.id),
            can_judge=True, next_pending=next_pending(s, p.id), flash=exc.message,
            flash_kind="error",
        )
    target = f"/proofs/{p.id}?flash={verdict}"
    s.commit()  # the verdict and its audit row are durable before the page shows them
    return RedirectResponse(target, status_code=303)
