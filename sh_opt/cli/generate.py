"""``sh-opt generate``: a random instance by the paper's rules (as sh_opt.generate).

    sh-opt generate --nodes N [--objects K] [--min-locations A] [--max-locations B]
                    [--alpha X] [--square M] [--exclude-start] [--disjoint]
                    --seed S [--name NAME] [--out FILE] [--format FMT]

The same options and seed give the same file, byte for byte. Without ``--out`` the instance
is printed (JSON unless ``--format`` says otherwise); ``--out`` writes atomically.
"""

from __future__ import annotations

from typing import Any

from ..errors import FormatError, InstanceError
from ..formats import detect, formats, write
from ..generate import generate

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("generate", help="generate a random instance",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    p.add_argument("--nodes", type=int, required=True, metavar="N", help="number of nodes")
    p.add_argument("--objects", type=int, default=4, metavar="K", help="objects (default 4)")
    p.add_argument("--min-locations", type=int, default=1, metavar="A",
                   help="fewest locations of an object (default 1)")
    p.add_argument("--max-locations", type=int, default=3, metavar="B",
                   help="most locations of an object (default 3)")
    p.add_argument("--alpha", type=float, default=1.0, metavar="X",
                   help="Dirichlet concentration (default 1 = flat)")
    p.add_argument("--square", type=float, default=None, metavar="M",
                   help="side of the coordinate square (default 100 x N)")
    p.add_argument("--exclude-start", action="store_true", help="no object at the start")
    p.add_argument("--disjoint", action="store_true", help="objects at disjoint nodes")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed (default 0)")
    p.add_argument("--name", default=None, help="instance name")
    p.add_argument("--out", metavar="FILE", default=None, help="output file (default stdout)")
    p.add_argument("--format", dest="fmt", default=None, metavar="FMT",
                   help="output format (default: from --out's extension, else json)")
    p.set_defaults(run=run)


def run(args: Any) -> int:
    fmt = detect(args.out or "", args.fmt if args.out else args.fmt or "json")
    if fmt.dumps is None:
        writable = ", ".join(n for n, f in formats().items() if f.dumps is not None)
        raise FormatError(f"format {fmt.name!r} cannot be written; writable formats: {writable}")
    inst = generate(args.nodes, args.objects, args.min_locations, args.max_locations,
                    args.alpha, args.square, args.seed, args.name,
                    exclude_start=args.exclude_start, disjoint=args.disjoint)
    if args.out:
        try:
            write(inst, args.out, fmt.name)
        except InstanceError as exc:
            raise (exc.located(path=args.out) if exc.path is None else exc) from None
    else:
        print(fmt.dumps(inst), end="")
    return 0
