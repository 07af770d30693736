"""Environments, tasks and hunts: the admin composes, everyone logged in reads."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, File, Form, Request, UploadFile
from fastapi.responses import HTMLResponse, RedirectResponse, Response
from sqlalchemy.orm import Session

from ..errors import ApiError
from ..models import Environment
from .access import CSRF, DB, Admin, Reader
from .kbmap import map_context
from .render import PageError, as_page, render

router = APIRouter(include_in_schema=False)

MAX_INSTANCE_BYTES = 5 * 1024 * 1024
"""Largest instance file the form accepts (the REST API has its own limit)."""


def get_environment(s: Session, env_id: int) -> Environment:
    """The environment ``env_id`` or a 404 page."""
    from .. import services

    return as_page(services.get_environment, s, env_id)


@router.get("/environments", response_class=HTMLResponse)
def environments(request: Request, user: Reader, s: DB) -> Response:
    """The environments; an admin can add one."""
    from .. import services

    return render(request, "environments.html", user, s, environments=services.list_environments(s))


@router.post("/environments", dependencies=CSRF)
async def add_environment(
    request: Request,
    instance: Annotated[UploadFile, File()],
    user: Admin,
    s: DB,
    name: Annotated[str, Form()] = "",
    strength: Annotated[str, Form()] = "2",
) -> Response:
    """Add an environment from an uploaded sh_opt JSON instance."""
    from .. import services

    raw = await instance.read(MAX_INSTANCE_BYTES + 1)
    try:
        if len(raw) > MAX_INSTANCE_BYTES:
            raise PageError(413, f"instance file over {MAX_INSTANCE_BYTES} bytes")
        try:
            data = json.loads(raw)
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise PageError(422, f"instance: not JSON ({exc})") from exc
        try:
            value = float(strength)
        except ValueError as exc:
            raise PageError(422, f"strength must be a positive number, got {strength!r}") from exc
        env = services.create_environment(s, data, name=name.strip() or None, strength=value)
    except (PageError, ApiError) as exc:
        s.rollback()
        return render(
            request, "environments.html", user, s, status=exc.status,
            environments=services.list_environments(s), flash=exc.message, flash_kind="error",
        )
    target = f"/environments/{env.id}?flash=environment"
    s.commit()  # durable before the redirect is followed
    return RedirectResponse(target, status_code=303)


@router.get("/environments/{env_id}", response_class=HTMLResponse)
def environment(
    request: Request,
    env_id: int,
    user: Reader,
    s: DB,
    object: str | None = None,
) -> Response:
    """One environment: its tasks and its knowledge base drawn as the map."""
    from .. import services

    env = get_environment(s, env_id)
    ctx = map_context(s, env, object)
    return render(
        request, "environment.html", user, s, env=env, tasks=services.list_tasks(s, env.id), **ctx
    )


@router.post("/environments/{env_id}/tasks", dependencies=CSRF)
def add_task(
    request: Request,
    env_id: int,
    user: Admin,
    s: DB,
    object: Annotated[str, Form()] = "",
    description: Annotated[str, Form()] = "",
) -> Response:
    """Add a task ("find X and take a picture") to an environment."""
    from .. import services

    env = get_environment(s, env_id)
    try:
        services.add_task(s, env.id, object.strip(), description.strip() or None)
    except ApiError as exc:
        s.rollback()
        env = get_environment(s, env_id)
        ctx = map_context(s, env, None)
        return render(
            request, "environment.html", user, s, status=exc.status, env=env,
            tasks=services.list_tasks(s, env.id), flash=exc.message, flash_kind="error", **ctx,
        )
    target = f"/environments/{env.id}?flash=task"
    s.commit()
    return RedirectResponse(target, status_code=303)


@router.post("/environments/{env_id}/strength", dependencies=CSRF)
def set_strength(
    request: Request,
    env_id: int,
    user: Admin,
    s: DB,
    strength: Annotated[str, Form()] = "",
) -> Response:
    """Set the Dirichlet prior strength of an environment (it changes every exported prior)."""
    from .. import services

    env = get_environment(s, env_id)
    try:
        value = float(strength)
        services.set_strength(s, env.id, value)
    except (ValueError, ApiError) as exc:
        s.rollback()
        env = get_environment(s, env_id)
        message = exc.message if isinstance(exc, ApiError) else (
            f"strength must be a positive number, got {strength!r}")
        return render(
            request, "environment.html", user, s, status=422, env=env,
            tasks=services.list_tasks(s, env.id), flash=message, flash_kind="error",
            **map_context(s, env, None),
        )
    target = f"/environments/{env.id}?flash=strength"
    s.commit()
    return RedirectResponse(target, status_code=303)


@router.get("/hunts/new", response_class=HTMLResponse)
def new_hunt(request: Request, user: Admin, s: DB, environment: int | None = None) -> Response:
    """Compose a hunt: choose the environment, then its objects and the robot."""
    return _hunt_form(request, user, s, environment)


def _hunt_form(
    request: Request, user: Any, s: Session, env_id: int | None, status: int = 200,
    **extra: Any,
) -> Response:
    """The compose form; an unknown environment id just leaves the choice open."""
    from .. import services

    env = s.get(Environment, env_id) if env_id is not None else None
    return render(
        request, "hunt_new.html", user, s, status=status,
        environments=services.list_environments(s), env=env,
        objects=services.environment_objects(s, env) if env is not None else [],
        robots=services.list_robots(s), **extra,
    )


@router.post("/hunts", dependencies=CSRF)
async def create_hunt(request: Request, user: Admin, s: DB) -> Response:
    """Create the hunt and assign it to the robot (``objects``: one form field per object)."""
    from .. import services

    form = await request.form()
    try:
        env_id = int(str(form.get("environment", "")))
    except ValueError:
        return _hunt_form(request, user, s, None, status=422,
                          flash="choose an environment", flash_kind="error")
    objects = [str(o) for o in form.getlist("objects")]
    robot = str(form.get("robot", ""))
    if not objects:
        return _hunt_form(request, user, s, env_id, status=422, selected=objects,
                          flash="choose at least one object", flash_kind="error")
    try:
        hunt = services.create_hunt(s, env_id, objects, robot)
    except ApiError as exc:
        s.rollback()
        return _hunt_form(request, user, s, env_id, status=exc.status, selected=objects,
                          flash=exc.message, flash_kind="error")
    target = f"/hunts/{hunt.id}?flash=hunt"
    s.commit()
    return RedirectResponse(target, status_code=303)
