"""``sh-opt user``: people who log in to the web pages.

    sh-opt user add NAME --role admin|verifier --password-stdin [--data DIR | --db URL]
    sh-opt user list [--data DIR | --db URL]

``add`` creates the user (or sets a new password of an existing one), reading the password
from the first line of standard input — never from the command line, where other users of the
machine could see it; it is stored as an argon2id hash.
"""

from __future__ import annotations

import sys
from typing import Any

from .serve import add_db_command, db_session

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("user", help="add people who log in to the web pages",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    sub = p.add_subparsers(dest="user_command", required=True, parser_class=type(p))
    a = add_db_command(sub, "add", "create a user or set its password")
    a.add_argument("name", metavar="NAME")
    a.add_argument("--role", required=True, choices=("admin", "verifier"))
    a.add_argument("--password-stdin", action="store_true", required=True,
                   help="read the password from the first line of standard input")
    add_db_command(sub, "list", "list users and robots")
    p.set_defaults(run=run)


def run(args: Any) -> int:
    password = None
    if args.user_command == "add":
        password = sys.stdin.readline().rstrip("\r\n")
        if not password:
            raise ValueError("no password on standard input")
    from ..service import services

    with db_session(args, create=args.user_command == "add") as s:
        if args.user_command == "add":
            user = services.create_user(s, args.name, args.role, password)
            s.commit()
            print(f"user {user.name!r} ({user.role}) can log in", file=sys.stderr)
        else:
            for u in services.list_users(s):
                print(f"{u.name}\t{u.role}\t{'password' if u.password_hash else '-'}")
    return 0
