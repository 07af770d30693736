"""``sh-opt validate PATH...``: check instance files, one line per file.

Every file is read and validated as ``sh_opt.read`` reads it (all are checked, whatever the
first one gives): a hunt file as it is, a TPPLIB ``.tpp`` as its documented default conversion
into a hunt (the instance ``sh-opt info`` describes and every hunt command uses). Each file
gets one line on stdout, ``PATH: OK (...)`` or the error (``PATH:LINE: field: what is wrong``;
``PATH: no such file``; ``PATH: is a folder, not an instance file``). ``--json`` prints one
JSON object per line and file instead: ``path``, ``ok``, then ``format``, ``name``,
``n_nodes``, ``n_objects``, ``cost_kind``, ``converted_from`` (``"tpplib"`` or null), or
``error``. The exit code is 0 if every file is valid, 2 otherwise.
"""

from __future__ import annotations

import json
from typing import Any

from ..errors import ShOptError
from ..formats import detect, read

__all__ = ["add_parser", "run", "check", "check_file"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("validate", help="check instance files",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    p.add_argument("paths", nargs="+", metavar="PATH", help="instance files")
    p.add_argument("--format", dest="fmt", default=None, metavar="FMT",
                   help="read every file in this format (default: from the extension)")
    p.add_argument("--json", action="store_true", help="one JSON object per line and file")
    p.set_defaults(run=run)


def check_file(path: str, fmt: str | None = None) -> dict[str, Any]:
    """Validate one file; the facts ``--json`` prints (``ok`` says whether it is valid)."""
    try:
        inst = read(path, fmt)
        f = detect(path, fmt)
    except (ShOptError, OSError, ValueError, MemoryError) as exc:
        if isinstance(exc, MemoryError):
            msg = "out of memory while reading the file"
        else:
            msg = str(exc) if not isinstance(exc, OSError) else exc.strerror or str(exc)
        return {"path": path, "ok": False,
                "error": msg if msg.startswith(f"{path}:") else f"{path}: {msg}"}
    return {"path": path, "ok": True, "format": f.name, "name": inst.name,
            "n_nodes": inst.n_nodes, "n_objects": inst.n_objects, "cost_kind": inst.cost_kind,
            "converted_from": f.name if f.to_hunt is not None else None}


def check(path: str, fmt: str | None = None) -> tuple[bool, str]:
    """Validate one file; return ``(ok, line to print)``."""
    r = check_file(path, fmt)
    if not r["ok"]:
        return False, r["error"]
    line = f"{path}: OK ({r['n_nodes']} nodes, {r['n_objects']} objects, {r['cost_kind']} costs"
    if r["converted_from"]:
        line += f"; a {r['converted_from']} file, checked as its default conversion to a hunt"
    return True, line + ")"


def run(args: Any) -> int:
    bad = 0
    for path in args.paths:
        if args.json:
            r = check_file(path, args.fmt)
            ok, line = r["ok"], json.dumps(r)
        else:
            ok, line = check(path, args.fmt)
        bad += not ok
        print(line, flush=True)
    return 2 if bad else 0
