"""The domain operations: environments, tasks, hunts, proofs, verdicts, the knowledge base.

Every function takes a SQLAlchemy :class:`~sqlalchemy.orm.Session` first, works through the
ORM (so every query is parametrised) and raises :class:`~sh_opt.service.errors.ApiError`
for what the caller got wrong; the caller's session commits. The REST API and the web pages
both call these functions and nothing else touches the tables.
"""

from __future__ import annotations

import datetime as dt
import json
import math
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

from sqlalchemy import distinct, func, select
from sqlalchemy.orm import Session

from .errors import ApiError
from .knowledge import object_knowledge, posterior_instance
from .models import Environment, Hunt, Proof, Task, User, Verdict, utcnow

__all__ = [
    "create_environment", "get_environment", "list_environments", "set_strength",
    "environment_instance", "add_task", "list_tasks", "environment_objects",
    "verified_finds", "knowledge", "knowledge_instance",
    "create_hunt", "get_hunt", "list_hunts", "check_hunt_access", "hunt_fields", "hunt_dict",
    "hunt_summary",
    "start_hunt", "finish_hunt", "abort_hunt",
    "get_proof", "check_proof_access", "proof_dict",
    "list_proofs", "pending_proofs", "set_verdict", "list_verdicts", "iso",
    "create_user", "set_password", "list_robots", "list_users",
]

NAME_MAX = 200


def iso(t: dt.datetime | None) -> str | None:
    """ISO 8601 in UTC (SQLite hands back naive datetimes: they are UTC)."""
    if t is None:
        return None
    if t.tzinfo is None:
        t = t.replace(tzinfo=dt.UTC)
    return t.astimezone(dt.UTC).isoformat().replace("+00:00", "Z")


@lru_cache(maxsize=256)
def _parse_instance(text: str) -> Any:
    from ..instance import Instance

    return Instance.from_dict(json.loads(text))


# ---------------------------------------------------------------------------- environments
def _check_strength(strength: Any) -> float:
    if isinstance(strength, bool) or not isinstance(strength, int | float) or not (
        math.isfinite(strength) and strength > 0
    ):
        raise ApiError(422, "invalid_strength",
                       f"strength must be a positive number, got {strength!r}", field="strength")
    return float(strength)


def create_environment(s: Session, instance: Mapping[str, Any], name: str | None = None,
                       strength: float = 2.0) -> Environment:
    """Store a validated sh_opt instance as a new environment.

    Raises
    ------
    ApiError
        422 ``invalid_instance`` naming the field of the instance at fault.
    """
    from ..errors import InstanceError
    from ..instance import Instance

    if not isinstance(instance, Mapping):
        raise ApiError(422, "invalid_instance", "the body must be an sh_opt JSON instance")
    try:
        inst = Instance.from_dict(instance)
    except (InstanceError, TypeError, ValueError, KeyError) as exc:
        fld = getattr(exc, "field", None)
        raise ApiError(422, "invalid_instance", f"invalid instance: {exc}",
                       field=f"instance.{fld}" if fld else "instance") from None
    env_name = name or inst.name or "environment"
    if len(env_name) > NAME_MAX:
        raise ApiError(422, "invalid_name", f"name longer than {NAME_MAX}", field="name")
    env = Environment(name=env_name, instance_json=json.dumps(inst.to_dict()),
                      strength=_check_strength(strength))
    s.add(env)
    s.flush()
    return env


def get_environment(s: Session, env_id: int) -> Environment:
    """The environment ``env_id`` (404 if there is none)."""
    env = s.get(Environment, env_id)
    if env is None:
        raise ApiError(404, "not_found", f"no environment {env_id}")
    return env


def list_environments(s: Session) -> list[Environment]:
    """Every environment, oldest first."""
    return list(s.scalars(select(Environment).order_by(Environment.id)))


def set_strength(s: Session, env_id: int, strength: float) -> Environment:
    """Set the Dirichlet prior strength of an environment."""
    env = get_environment(s, env_id)
    env.strength = _check_strength(strength)
    return env


def environment_instance(env: Environment) -> Any:
    """The typed-in :class:`sh_opt.Instance` of an environment."""
    return _parse_instance(env.instance_json)


def add_task(s: Session, env_id: int, obj: str, description: str | None = None) -> Task:
    """Add "find ``obj`` and take a picture" to an environment.

    An object the instance does not list gets a uniform prior over all nodes.
    """
    env = get_environment(s, env_id)
    if not isinstance(obj, str) or not obj.strip() or len(obj) > NAME_MAX:
        raise ApiError(422, "invalid_object", f"invalid object name {obj!r}", field="object")
    if s.scalars(select(Task).where(Task.environment_id == env.id, Task.object == obj)).first():
        raise ApiError(409, "duplicate_task", f"environment {env.id} already has a task for "
                       f"{obj!r}", field="object")
    task = Task(environment_id=env.id, object=obj,
                description=description or f"find the {obj} and take a picture")
    s.add(task)
    s.flush()
    return task


def list_tasks(s: Session, env_id: int) -> list[Task]:
    """The tasks of an environment."""
    get_environment(s, env_id)
    return list(s.scalars(select(Task).where(Task.environment_id == env_id).order_by(Task.id)))


def environment_objects(s: Session, env: Environment) -> list[str]:
    """Objects a hunt in ``env`` may ask for: the instance's, then those of added tasks."""
    names = [o.name for o in environment_instance(env).objects]
    for (obj,) in s.execute(select(Task.object).where(Task.environment_id == env.id)
                            .order_by(Task.id)):
        if obj not in names:
            names.append(obj)
    return names


# ---------------------------------------------------------------------------- knowledge base
def verified_finds(s: Session, env_id: int) -> dict[str, dict[str, int]]:
    """``{object: {node: finds}}``: verified proofs in the environment's hunts.

    Several verified pictures of one object at one node in one hunt are one find.
    """
    rows = s.execute(
        select(Proof.object, Proof.node, func.count(distinct(Proof.hunt_id)))
        .join(Hunt, Hunt.id == Proof.hunt_id)
        .where(Hunt.environment_id == env_id, Proof.state == "verified")
        .group_by(Proof.object, Proof.node)
    ).all()
    out: dict[str, dict[str, int]] = {}
    for obj, node, n in rows:
        out.setdefault(obj, {})[node] = int(n)
    return out


def knowledge_instance(s: Session, env_id: int, objects: Sequence[str] | None = None) -> Any:
    """The environment's instance with the knowledge base's priors (see ``knowledge``)."""
    env = get_environment(s, env_id)
    inst = environment_instance(env)
    extra = [o for o in environment_objects(s, env) if o not in inst.object_index]
    return posterior_instance(inst, verified_finds(s, env.id), env.strength,
                              extra_objects=extra, objects=objects)


def knowledge(s: Session, env_id: int) -> dict[str, Any]:
    """The knowledge base of an environment, for people and pages.

    ``{"environment", "strength", "nodes", "start", "coords", "edges", "objects": [{"name",
    "categories", "pseudo", "counts", "mean", "nodes": {node: p}}]}``; ``coords`` is
    ``{node: [x, y]}`` or ``None``, ``edges`` the map's ``[a, b, cost]``.
    """
    env = get_environment(s, env_id)
    inst = environment_instance(env)
    finds = verified_finds(s, env.id)
    objs = []
    for name in environment_objects(s, env):
        obj = inst.objects[inst.object_index[name]] if name in inst.object_index else None
        placements = None if obj is None else [
            ([inst.nodes[i] for i in p.nodes], p.prob) for p in obj.placements
        ]
        objs.append(object_knowledge(name, inst.nodes, placements, finds.get(name, {}),
                                     env.strength).to_dict())
    coords = None
    if inst.coords is not None:
        coords = {n: [float(x), float(y)] for n, (x, y) in zip(inst.nodes, inst.coords,
                                                                 strict=True)}
    return {"environment": env.id, "name": env.name, "strength": env.strength,
            "nodes": list(inst.nodes), "start": inst.nodes[inst.start], "coords": coords,
            "edges": inst.edge_list(), "objects": objs}


# ---------------------------------------------------------------------------- hunts
def create_hunt(s: Session, env_id: Any, objects: Any, robot: Any) -> Hunt:
    """Assign the tasks ``objects`` of an environment to a robot.

    The hunt keeps the instance to plan on: the knowledge base's prior at this moment,
    restricted to the hunt's objects.
    """
    if isinstance(env_id, bool) or not isinstance(env_id, int):
        raise ApiError(422, "invalid_body", f"environment must be an id, got {env_id!r}",
                       field="environment")
    try:
        env = get_environment(s, env_id)
    except ApiError:
        raise ApiError(422, "unknown_environment", f"unknown environment {env_id!r}",
                       field="environment") from None
    if (not isinstance(objects, list) or not objects
            or not all(isinstance(o, str) for o in objects)):
        raise ApiError(422, "invalid_body", "objects must be a non-empty list of names",
                       field="objects")
    if len(set(objects)) != len(objects):
        dup = next(o for o in objects if objects.count(o) > 1)
        raise ApiError(422, "duplicate_object", f"object {dup!r} is listed twice",
                       field="objects")
    known = environment_objects(s, env)
    for o in objects:
        if o not in known:
            raise ApiError(422, "unknown_object",
                           f"unknown object {o!r} in environment {env.id}", field="objects")
    user = s.scalars(select(User).where(User.name == robot)).first() if isinstance(
        robot, str) else None
    if user is None or user.role != "robot":
        raise ApiError(422, "unknown_robot", f"unknown robot {robot!r}", field="robot")
    inst = knowledge_instance(s, env.id, objects=objects)
    hunt = Hunt(environment_id=env.id, robot_id=user.id, objects=list(objects),
                state="assigned", instance_json=json.dumps(inst.to_dict()))
    s.add(hunt)
    s.flush()
    return hunt


def get_hunt(s: Session, hunt_id: int) -> Hunt:
    """The hunt ``hunt_id`` (404 if there is none)."""
    hunt = s.get(Hunt, hunt_id)
    if hunt is None:
        raise ApiError(404, "not_found", f"no hunt {hunt_id}")
    return hunt


def check_hunt_access(hunt: Hunt, user: User) -> None:
    """A robot sees only its own hunts (403); people see every hunt."""
    if user.role == "robot" and hunt.robot_id != user.id:
        raise ApiError(403, "not_your_hunt", f"hunt {hunt.id} is not assigned to {user.name!r}")


def list_hunts(s: Session, robot_id: int | None = None, state: str | None = None,
               environment_id: int | None = None) -> list[Hunt]:
    """Hunts, newest first, optionally of one robot, state or environment."""
    q = select(Hunt).order_by(Hunt.id.desc())
    if robot_id is not None:
        q = q.where(Hunt.robot_id == robot_id)
    if state is not None:
        q = q.where(Hunt.state == state)
    if environment_id is not None:
        q = q.where(Hunt.environment_id == environment_id)
    return list(s.scalars(q))


def hunt_fields(hunt: Any, robot_name: str) -> dict[str, Any]:
    """The hunt's own fields as the REST API shows them, from a :class:`Hunt` or a row."""
    return {
        "id": hunt.id, "state": hunt.state, "environment": hunt.environment_id,
        "robot": robot_name, "objects": list(hunt.objects),
        "created_at": iso(hunt.created_at), "started_at": iso(hunt.started_at),
        "finished_at": iso(hunt.finished_at), "travelled": hunt.travelled,
        "path": hunt.path,
    }


def hunt_dict(hunt: Hunt, *, with_instance: bool = True) -> dict[str, Any]:
    """The hunt as the REST API shows it (with the instance to plan on)."""
    out = hunt_fields(hunt, hunt.robot.name)
    if with_instance:
        out["instance"] = json.loads(hunt.instance_json)
    return out


def hunt_summary(s: Session, hunt: Hunt) -> dict[str, Any]:
    """The hunt with its proof counts and the offline optimum of what it found.

    ``offline_optimum`` is the realised offline optimum: the length of the shortest open path
    from the start, on the metric closure of the hunt's instance, that reveals every object at
    the node of its *verified* proof (unverified and rejected proofs do not count; an object
    visible from several nodes may be revealed from any node of its placement), computed
    exactly by :func:`sh_opt.routing.covering_path`. It is ``None`` until every object of the
    hunt has a verified proof. ``travelled`` is what the robot reported at finish.
    """
    from ..routing import covering_path

    out = hunt_dict(hunt, with_instance=False)
    proofs = list_proofs(s, hunt.id)
    out["proofs"] = {st: sum(p.state == st for p in proofs)
                     for st in ("unverified", "verified", "rejected")}
    where = {p.object: p.node for p in proofs if p.state == "verified"}
    out["offline_optimum"] = None
    if all(o in where for o in hunt.objects):
        inst = _parse_instance(hunt.instance_json)
        groups = []
        for o in hunt.objects:
            v = inst.node_index[where[o]]
            pls = [p.nodes for p in inst.objects[inst.object_index[o]].placements if v in p.nodes]
            groups.append(frozenset(pls[0]) if pls else frozenset([v]))
        out["offline_optimum"] = float(covering_path(inst.cost, inst.start, groups).cost)
    return out


def _transition(hunt: Hunt, allowed_from: tuple[str, ...], to: str) -> None:
    if hunt.state not in allowed_from:
        raise ApiError(409, "invalid_transition",
                       f"hunt {hunt.id} is {hunt.state!r}; it cannot become {to!r}")
    hunt.state = to


def start_hunt(hunt: Hunt) -> Hunt:
    """``assigned -> running`` (a no-op on a running hunt)."""
    if hunt.state != "running":
        _transition(hunt, ("assigned",), "running")
        hunt.started_at = utcnow()
    return hunt


def finish_hunt(s: Session, hunt: Hunt, travelled: Any = None, path: Any = None) -> Hunt:
    """``running -> done``, with the distance the robot reports and its path of node names."""
    if travelled is not None and (isinstance(travelled, bool) or not isinstance(
            travelled, int | float) or not math.isfinite(travelled) or travelled < 0):
        raise ApiError(422, "invalid_body", f"travelled must be a non-negative number, got "
                       f"{travelled!r}", field="travelled")
    if path is not None:
        inst = _parse_instance(hunt.instance_json)
        if not isinstance(path, list) or not all(isinstance(v, str) for v in path):
            raise ApiError(422, "invalid_body", "path must be a list of node names",
                           field="path")
        for v in path:
            if v not in inst.node_index:
                raise ApiError(422, "unknown_node", f"unknown node {v!r} in path", field="path")
    _transition(hunt, ("running",), "done")
    hunt.finished_at = utcnow()
    hunt.travelled = None if travelled is None else float(travelled)
    hunt.path = path
    return hunt


def abort_hunt(hunt: Hunt) -> Hunt:
    """``assigned | running -> aborted``."""
    _transition(hunt, ("assigned", "running"), "aborted")
    hunt.finished_at = utcnow()
    return hunt


# ---------------------------------------------------------------------------- proofs
def get_proof(s: Session, proof_id: int) -> Proof:
    """The proof ``proof_id`` (404 if there is none)."""
    proof = s.get(Proof, proof_id)
    if proof is None:
        raise ApiError(404, "not_found", f"no proof {proof_id}")
    return proof


def check_proof_access(proof: Proof, user: User) -> None:
    """A robot sees only the proofs of its own hunts."""
    if user.role == "robot" and proof.robot_id != user.id:
        raise ApiError(403, "not_your_hunt", f"proof {proof.id} is not from {user.name!r}")


def proof_dict(proof: Proof) -> dict[str, Any]:
    """The proof as the REST API shows it."""
    return {"id": proof.id, "state": proof.state, "object": proof.object, "node": proof.node,
            "hunt": proof.hunt_id, "image_sha256": proof.image_sha256,
            "image_type": proof.image_type, "image_size": proof.image_size,
            "created_at": iso(proof.created_at)}


def list_proofs(s: Session, hunt_id: int) -> list[Proof]:
    """The proofs of a hunt, in upload order."""
    return list(s.scalars(select(Proof).where(Proof.hunt_id == hunt_id).order_by(Proof.id)))


def pending_proofs(s: Session, env_id: int | None = None) -> list[Proof]:
    """Unverified proofs (of one environment), oldest first: the verifiers' queue."""
    q = select(Proof).where(Proof.state == "unverified").order_by(Proof.id)
    if env_id is not None:
        q = q.join(Hunt, Hunt.id == Proof.hunt_id).where(Hunt.environment_id == env_id)
    return list(s.scalars(q))


def set_verdict(s: Session, proof_id: int, user: User, verdict: Any) -> Proof:
    """Judge a proof (verifiers and admins); every change is written to the audit log.

    A verdict may be changed later (a wrong approval corrected); giving the state the proof
    already has changes nothing and logs nothing.
    """
    if user.role not in ("verifier", "admin"):
        raise ApiError(403, "wrong_role", "only verifiers and admins judge proofs")
    if verdict not in ("verified", "rejected"):
        raise ApiError(422, "invalid_verdict",
                       f"verdict must be 'verified' or 'rejected', got {verdict!r}",
                       field="verdict")
    proof = get_proof(s, proof_id)
    if proof.state != verdict:
        s.add(Verdict(proof_id=proof.id, user_id=user.id, from_state=proof.state,
                      to_state=verdict))
        proof.state = verdict
        s.flush()
    return proof


def list_verdicts(s: Session, proof_id: int | None = None) -> list[dict[str, Any]]:
    """The audit log (of one proof), oldest first."""
    q = select(Verdict).order_by(Verdict.id)
    if proof_id is not None:
        q = q.where(Verdict.proof_id == proof_id)
    return [{"id": v.id, "proof": v.proof_id, "user": v.user.name, "from": v.from_state,
             "to": v.to_state, "at": iso(v.created_at)} for v in s.scalars(q)]


# ---------------------------------------------------------------------------- users
def create_user(s: Session, name: str, role: str, password: str | None = None) -> User:
    """Create a user (or robot), or set the password of an existing one with that role.

    See :func:`sh_opt.service.accounts.add_user` (argon2id hash; robots get no password).
    """
    from .accounts import add_user

    return add_user(s, name, role, password)


def set_password(s: Session, user: User, password: str) -> User:
    """Give a person a new password (stored as argon2id)."""
    from .accounts import add_user

    return add_user(s, user.name, user.role, password)


def list_robots(s: Session) -> list[User]:
    """Every robot (users of role ``robot``), by name."""
    return list(s.scalars(select(User).where(User.role == "robot").order_by(User.name)))


def list_users(s: Session) -> list[User]:
    """Every user and robot, by name."""
    return list(s.scalars(select(User).order_by(User.name)))
