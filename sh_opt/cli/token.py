"""``sh-opt token``: API tokens of users and robots, without the web pages.

    sh-opt token add NAME --role admin|verifier|robot [--data DIR | --db URL]
    sh-opt token list [--data DIR | --db URL]
    sh-opt token revoke PREFIX [--data DIR | --db URL]

``add`` creates the user or robot if needed and prints a new token on stdout — the only time
it is shown; the database keeps its SHA-256. ``list`` shows each token's prefix, owner, role
and state; ``revoke`` ends the token with that prefix.
"""

from __future__ import annotations

from typing import Any

from .serve import add_db_command, db_session

__all__ = ["add_parser", "run"]

ROLES = ("admin", "verifier", "robot")


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("token", help="create, list and revoke API tokens",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    sub = p.add_subparsers(dest="token_command", required=True, parser_class=type(p))
    a = add_db_command(sub, "add", "create a user/robot if needed and print a new token")
    a.add_argument("name", metavar="NAME")
    a.add_argument("--role", required=True, choices=ROLES)
    add_db_command(sub, "list", "list tokens (prefix, user, role, state)")
    r = add_db_command(sub, "revoke", "revoke the token with this prefix")
    r.add_argument("prefix", metavar="PREFIX")
    p.set_defaults(run=run)


def run(args: Any) -> int:
    from ..service import accounts, services
    from ..service.errors import ApiError

    with db_session(args, create=args.token_command == "add") as s:
        if args.token_command == "add":
            _, token = accounts.add_token(s, args.name, args.role)
            s.commit()
            print(token, flush=True)
        elif args.token_command == "list":
            for t, u in accounts.list_tokens(s):
                state = f"revoked {services.iso(t.revoked_at)}" if t.revoked_at else "live"
                print(f"{t.prefix}\t{u.name}\t{u.role}\t{services.iso(t.created_at)}\t{state}")
        else:
            n = accounts.revoke_token(s, args.prefix)
            if not n:
                raise ApiError(404, "not_found", f"no live token {args.prefix!r}")
            print(f"revoked {n} token")
    return 0
