"""Each robot's hunts with the distance travelled against the offline optimum; one hunt's page."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Request
from fastapi.responses import HTMLResponse, Response
from sqlalchemy.orm import Session

from ..models import Hunt
from .access import DB, Reader
from .distances import hunt_distances
from .render import as_page, render

router = APIRouter(include_in_schema=False)

HUNTS_PER_ROBOT = 50
"""The robots page shows each robot's latest hunts, at most this many (each costs an offline
optimum)."""


def _row(s: Session, hunt: Hunt) -> dict[str, Any]:
    from .. import services

    proofs = services.list_proofs(s, hunt.id)
    summary = services.hunt_summary(s, hunt)
    return {
        "hunt": hunt,
        "proofs": proofs,
        "n_found": len({p.object for p in proofs if p.state == "verified"}),
        "d": hunt_distances(hunt, proofs, summary),
    }


@router.get("/robots", response_class=HTMLResponse)
def robots_page(request: Request, user: Reader, s: DB) -> Response:
    """Every robot with its hunts, newest first."""
    from .. import services

    sections = []
    for robot in services.list_robots(s):
        hunts = sorted(services.list_hunts(s, robot_id=robot.id), key=lambda h: -h.id)
        sections.append({
            "robot": robot, "rows": [_row(s, h) for h in hunts[:HUNTS_PER_ROBOT]],
            "n_hunts": len(hunts),
        })
    return render(request, "robots.html", user, s, sections=sections)


@router.get("/hunts/{hunt_id}", response_class=HTMLResponse)
def hunt_page(request: Request, hunt_id: int, user: Reader, s: DB) -> Response:
    """One hunt: its objects, state, proofs and distances."""
    from .. import services

    hunt = as_page(services.get_hunt, s, hunt_id)
    return render(request, "hunt.html", user, s, **_row(s, hunt))
