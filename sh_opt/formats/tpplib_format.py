"""The TPPLIB ``.tpp`` format (read-only), as the registry sees it.

A ``.tpp`` file is a traveling purchaser problem, not a hunt. :func:`sh_opt.read` converts it
with the documented default rule of :func:`sh_opt.tpp.to_hunt` (softmax of the prices over
the 3 cheapest markets of each product, beta 1; TPPLIB's truncated distances): the hunt every
command that takes a file uses. The TPP itself comes from :func:`sh_opt.tpp.read_tpp` (or
``sh_opt.formats.read_raw``); other conversions from :func:`sh_opt.tpp.to_hunt` or
``sh-opt convert X.tpp out.json --rule ...``; it is solved by :func:`sh_opt.tpp.solve` or
``sh-opt tpp solve X.tpp``.
"""

from __future__ import annotations

from typing import Any

__all__ = ["loads", "to_hunt"]


def loads(text: str, source: str) -> Any:
    """The :class:`~sh_opt.tpp.TPPInstance` of a TPPLIB text."""
    from ..tpp.reader import loads as tpp_loads

    return tpp_loads(text, source)


def to_hunt(tpp: Any) -> Any:
    """The default conversion into a hunt (:func:`sh_opt.tpp.to_hunt` with its defaults)."""
    from ..tpp.convert import to_hunt as convert

    return convert(tpp)
