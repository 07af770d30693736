"""``sh-opt generate``: random instances by the paper's rules (as sh_opt.generate).

    sh-opt generate --nodes N [--objects K] [--min-locations A] [--max-locations B]
                    [--alpha X] [--square M] [--exclude-start] [--disjoint]
                    --seed S [--count C] [--name NAME] [--out FILE|DIR/] [--format FMT]
                    [--json]

The same options and seed give the same file, byte for byte. Without ``--out`` the instance
is printed (JSON unless ``--format`` says otherwise); ``--out`` writes atomically.

A suite: ``--count C`` makes C instances with the seeds S, S+1, ..., S+C-1. Then ``--out``
is either a folder (an existing one, or a path ending in ``/``, which is created), where each
instance goes to ``<name>.<ext>`` (``<ext>`` of ``--format``, default json), or a file pattern
holding ``{i}`` (0, 1, ...) and/or ``{seed}``, e.g. ``suite/g-{seed}.json`` (its folders are
created too). ``--name`` may
hold ``{i}`` and ``{seed}`` too; without either, ``-s<seed>`` is appended to keep the names
apart (the default name ``gen-n<N>-k<K>-s<seed>`` already holds the seed). Every parameter
is checked, and every target computed, before the first file is written.

``--json`` prints one JSON object per line and file written: ``path``, ``name``, ``seed``,
``n_nodes``, ``n_objects``, ``format``.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from typing import Any

from ..errors import FormatError, InstanceError
from ..formats import detect, formats, write
from ..generate import generate

__all__ = ["add_parser", "run", "targets"]

_PLACEHOLDERS = ("{i}", "{seed}")

#: ``sh_opt.generate``'s keywords and the flags that set them (its messages name keywords).
_FLAGS = {"n_nodes": "--nodes", "n_objects": "--objects", "min_locations": "--min-locations",
          "max_locations": "--max-locations", "alpha": "--alpha", "square": "--square",
          "seed": "--seed"}
_KEYWORD = re.compile(r"\b(" + "|".join(_FLAGS) + r")\b(=?)")  # max_locations=3: --max-locations 3


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("generate", help="generate random instances",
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
    p.add_argument("--count", type=int, default=1, metavar="C",
                   help="make C instances, seeds S..S+C-1 (needs --out: a folder or a "
                        "pattern with {i} or {seed})")
    p.add_argument("--name", default=None, help="instance name (may hold {i} and {seed})")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="output file, folder or pattern (default stdout)")
    p.add_argument("--format", dest="fmt", default=None, metavar="FMT",
                   help="output format (default: from --out's extension, else json)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object per file written (needs --out)")
    p.set_defaults(run=run)


def _is_folder(out: str) -> bool:
    return out.endswith(("/", os.sep)) or Path(out).is_dir()


def targets(out: str, seeds: list[int], names: list[str], ext: str) -> list[Path]:
    """The file of each instance: in a folder, or from a pattern with ``{i}``/``{seed}``."""
    if _is_folder(out):
        paths = [Path(out) / f"{name}{ext}" for name in names]
    elif not any(ph in out for ph in _PLACEHOLDERS):
        if len(seeds) > 1:
            raise FormatError(f"--count {len(seeds)} needs --out to be a folder (end it with "
                              "'/') or a pattern holding {i} or {seed}", path=out)
        paths = [Path(out)]  # one file, named literally
    else:
        try:
            paths = [Path(out.format(i=i, seed=s)) for i, s in enumerate(seeds)]
        except (KeyError, IndexError, ValueError) as exc:
            raise FormatError(f"bad --out pattern ({exc}); use {{i}} and {{seed}} only",
                              path=out) from None
    if len(set(paths)) != len(paths):
        raise FormatError("two instances would go to the same file; put {i} or {seed} in "
                          "--out or --name", path=out)
    return paths


def _names(pattern: str | None, seeds: list[int]) -> list[str | None]:
    if pattern is None:
        return [None] * len(seeds)
    keep = any(ph in pattern for ph in _PLACEHOLDERS) or len(seeds) == 1
    try:
        return [pattern.format(i=i, seed=s) if keep else f"{pattern}-s{s}"
                for i, s in enumerate(seeds)]
    except (KeyError, IndexError, ValueError) as exc:
        raise FormatError(f"bad --name pattern {pattern!r} ({exc}); use {{i}} and {{seed}} "
                          "only") from None


def run(args: Any) -> int:
    count = args.count
    if count < 1:
        raise ValueError(f"--count must be at least 1, got {count}")
    if (count > 1 or args.json) and not args.out:
        need = "--json" if count == 1 else f"--count {count}"
        raise ValueError(f"{need} needs --out (a folder, or a pattern with {{i}} or {{seed}})")
    folder = bool(args.out) and _is_folder(args.out)
    fmt = detect(args.out or "", args.fmt if args.out and not folder else args.fmt or "json")
    if fmt.dumps is None:
        writable = ", ".join(n for n, f in formats().items() if f.dumps is not None)
        raise FormatError(f"format {fmt.name!r} cannot be written; writable formats: {writable}")
    seeds = list(range(args.seed, args.seed + count))
    names = _names(args.name, seeds)

    def make(seed: int, name: str | None) -> Any:
        return generate(args.nodes, args.objects, args.min_locations, args.max_locations,
                        args.alpha, args.square, seed, name,
                        exclude_start=args.exclude_start, disjoint=args.disjoint)

    try:  # every parameter checked before anything is written
        first = make(seeds[0], names[0])
    except ValueError as exc:  # the library names keywords; the command line names flags
        if isinstance(exc, InstanceError):
            raise
        raise ValueError(_KEYWORD.sub(lambda m: _FLAGS[m.group(1)] + " " * len(m.group(2)),
                                      str(exc))) from None
    if not args.out:
        print(fmt.dumps(first), end="")
        return 0
    ext = fmt.extensions[0] if fmt.extensions else f".{fmt.name}"
    real_names = [first.name] + [
        n if n is not None else f"gen-n{args.nodes}-k{args.objects}-s{s}"
        for s, n in zip(seeds[1:], names[1:], strict=True)
    ]
    paths = targets(args.out, seeds, real_names, ext)
    if folder:
        Path(args.out).mkdir(parents=True, exist_ok=True)
    elif any(ph in args.out for ph in _PLACEHOLDERS):  # a pattern: its folders too
        for parent in sorted({p.parent for p in paths}):
            parent.mkdir(parents=True, exist_ok=True)
    for k, (seed, name, path) in enumerate(zip(seeds, names, paths, strict=True)):
        inst = first if k == 0 else make(seed, name)
        try:
            write(inst, path, fmt.name)
        except InstanceError as exc:
            raise (exc.located(path=str(path)) if exc.path is None else exc) from None
        if args.json:
            print(json.dumps({"path": str(path), "name": inst.name, "seed": seed,
                              "n_nodes": inst.n_nodes, "n_objects": inst.n_objects,
                              "format": fmt.name}), flush=True)
    return 0
