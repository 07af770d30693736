"""The TPPLIB ``.tpp`` format (read-only): ``sh_opt.read("X.tpp")`` returns a TPPInstance.

A ``.tpp`` file is a traveling purchaser problem, not a hunt: :func:`sh_opt.read` returns a
:class:`sh_opt.tpp.TPPInstance` (truncated Euclidean distances, as behind TPPLIB's published
optima). :func:`sh_opt.formats.read_instance` (used by every command that needs a hunt)
converts it with the default rule of :func:`sh_opt.tpp.to_hunt`. Turn it into a hunt with
:func:`sh_opt.tpp.to_hunt` or ``sh-opt convert X.tpp
out.json``; solve it with :func:`sh_opt.tpp.solve` or ``sh-opt tpp solve X.tpp``.
"""

from __future__ import annotations

from typing import Any

from . import Format, register_format

__all__ = ["TPPLIB"]


def _loads(text: str, source: str) -> Any:
    from ..tpp.reader import loads

    return loads(text, source)


def _to_hunt(tpp: Any) -> Any:
    from ..tpp.convert import to_hunt

    return to_hunt(tpp)


TPPLIB = register_format(Format("tpplib", (".tpp",), _loads, None, _to_hunt))
