"""``sh-opt convert IN OUT``: convert an instance file between formats.

    sh-opt convert IN OUT [--from FMT] [--to FMT] [--json]

Formats come from the extensions unless ``--from`` / ``--to`` name them (``sh-opt convert
--help`` lists the registered ones). The output is written atomically: on any error nothing
(not even a partial file) is left at OUT. ``--json`` prints one JSON object describing what
was written: ``input``, ``output``, ``from``, ``to``, ``name``, ``n_nodes``, ``n_objects``,
``cost_kind``.

Extension point: a reader may return something that is not yet an
:class:`~sh_opt.Instance` (e.g. a problem of another kind that needs options to become a
hunt). :data:`CONVERTERS` maps such a type to ``hook(obj, args) -> Instance``, and
:data:`OPTION_HOOKS` lists functions ``add(parser)`` that add the options those hooks read.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from ..errors import FormatError, InstanceError
from ..formats import detect, formats, read_raw, write
from ..instance import Instance

__all__ = ["add_parser", "run", "to_instance", "CONVERTERS", "OPTION_HOOKS"]

#: type of a read result -> ``hook(obj, args) -> Instance``.
CONVERTERS: dict[type, Callable[[Any, Any], Instance]] = {}
#: functions ``add(parser)`` adding the options the converters read.
OPTION_HOOKS: list[Callable[[Any], None]] = []


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("convert", help="convert an instance between formats",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""),
                              epilog=f"formats: {', '.join(formats())}")
    p.add_argument("input", metavar="IN", help="input file")
    p.add_argument("output", metavar="OUT", help="output file")
    p.add_argument("--from", dest="from_fmt", default=None, metavar="FMT",
                   help="input format (default: from IN's extension)")
    p.add_argument("--to", dest="to_fmt", default=None, metavar="FMT",
                   help="output format (default: from OUT's extension)")
    p.add_argument("--json", action="store_true", help="print what was written as JSON")
    for add in OPTION_HOOKS:
        add(p)
    p.set_defaults(run=run)


def to_instance(obj: Any, args: Any) -> Instance:
    """The read result as an instance (through :data:`CONVERTERS` if it is not one)."""
    if isinstance(obj, Instance):
        return obj
    for kind, hook in CONVERTERS.items():
        if isinstance(obj, kind):
            return hook(obj, args)
    raise FormatError(f"{args.input}: read a {type(obj).__name__}, which cannot be converted")


def _converter_options_given(args: Any) -> list[str]:
    """The converter options (:data:`OPTION_HOOKS`) set to other than their defaults, as
    ``--flag value``."""
    import argparse

    scratch = argparse.ArgumentParser(add_help=False)
    for add in OPTION_HOOKS:
        add(scratch)
    given = []
    for action in scratch._actions:
        value = getattr(args, action.dest, action.default)
        if value != action.default:
            given.append(f"{action.option_strings[0]} {value}")
    return given


def run(args: Any) -> int:
    out_fmt = detect(args.output, args.to_fmt)  # fail on a bad OUT before any work
    if out_fmt.dumps is None:
        raise FormatError(f"format {out_fmt.name!r} cannot be written", path=args.output)
    in_fmt = detect(args.input, args.from_fmt)
    raw = read_raw(args.input, in_fmt.name)
    given = _converter_options_given(args) if isinstance(raw, Instance) else []
    if given:  # e.g. --beta on a .json: it would be ignored without a word
        raise FormatError(f"{', '.join(given)}: conversion options of TPPLIB (.tpp) input; "
                          f"this is a {in_fmt.name} file, already a hunt", path=args.input)
    inst = to_instance(raw, args)
    try:
        write(inst, args.output, out_fmt.name)
    except InstanceError as exc:  # what the output format cannot hold
        raise (exc.located(path=args.output) if exc.path is None else exc) from None
    if getattr(args, "json", False):
        print(json.dumps({"input": args.input, "output": args.output, "from": in_fmt.name,
                          "to": out_fmt.name, "name": inst.name, "n_nodes": inst.n_nodes,
                          "n_objects": inst.n_objects, "cost_kind": inst.cost_kind}))
    return 0


# the .tpp converter (options rule/beta/markets/products/seed live in sh_opt/cli/tpp.py)
from ..tpp import TPPInstance  # noqa: E402
from .tpp import convert_options, convert_tpp  # noqa: E402

CONVERTERS[TPPInstance] = convert_tpp
OPTION_HOOKS.append(convert_options)
