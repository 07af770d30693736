"""The hunt service's web pages: server-rendered HTML (Jinja2), plain forms, no front-end build.

:func:`install` is called by :func:`sh_opt.service.app.create_app` after the REST router is
included. Pages (all but ``/login`` need a logged-in person; robots have no password and use
the REST API):

==========================  ================  ==============================================
path                        who               what
==========================  ================  ==============================================
``/login``, ``/logout``     anyone            log in (rate-limited by the backend), log out
``/``                       admin, verifier   overview: pending proofs, hunts, environments
``/environments``           admin, verifier   list; admin: add one (sh_opt JSON instance)
``/environments/{id}``      admin, verifier   tasks (admin adds them) and the knowledge map
``/hunts/new``              admin             compose a hunt: environment, objects, robot
``/hunts/{id}``             admin, verifier   one hunt: proofs, distance vs offline optimum
``/proofs``                 admin, verifier   proofs awaiting a verdict
``/proofs/{id}``            admin, verifier   picture, object, node, robot, time; verdict
``/robots``                 admin, verifier   each robot's hunts: travelled vs offline optimum
==========================  ================  ==============================================

Every POST form carries the CSRF token and is checked by :func:`sh_opt.service.csrf.protect`.
"""

from __future__ import annotations

from typing import Any

__all__ = ["install"]


def install(app: Any) -> None:
    """Add the pages, their static files and their error pages to ``app``."""
    from .pages import install as _install

    _install(app)
