"""The format registry: every built-in format listed once, with lazy loaders.

Nothing registers itself by being imported: :data:`BUILTIN` below is the list, and each
format's code (``json_format``, ``dat_format``, ``tpplib_format``, ``graphml_format``) is
imported only when a file of that format is read or written. So ``import sh_opt`` imports no
format module, the registry does not depend on :mod:`sh_opt.tpp` (nor the other way round), and
the list of formats and extensions is known without importing jsonschema, networkx or the TPP
solver. A plugin adds a format with :func:`register_format`.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import FormatError

__all__ = ["Format", "BUILTIN", "register_format", "formats", "detect", "lazy"]


class lazy:  # noqa: N801  (a small callable, named like a function)
    """``lazy("json_format", "loads")``: a callable that imports ``sh_opt.formats.json_format``
    on its first call and forwards to its ``loads``."""

    __slots__ = ("module", "attr", "_fn")

    def __init__(self, module: str, attr: str) -> None:
        self.module = module if "." in module else f"sh_opt.formats.{module}"
        self.attr = attr
        self._fn: Callable[..., Any] | None = None

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        if self._fn is None:
            self._fn = getattr(importlib.import_module(self.module), self.attr)
        return self._fn(*args, **kwargs)

    def __repr__(self) -> str:
        return f"lazy({self.module!r}, {self.attr!r})"


@dataclass(frozen=True)
class Format:
    """A registered file format.

    Attributes
    ----------
    name
        Registry name, e.g. ``"json"``.
    extensions
        File extensions (with the dot) that select this format.
    loads
        ``loads(text, source) -> object``; ``source`` names the file in error messages. A hunt
        format returns an :class:`~sh_opt.Instance`; a format of another problem kind returns
        its own object (``tpplib``: a :class:`sh_opt.tpp.TPPInstance`).
    dumps
        ``dumps(instance) -> str``, or ``None`` for a read-only format.
    to_hunt
        For a format of another problem kind: ``to_hunt(obj) -> Instance``, the documented
        default conversion applied by :func:`sh_opt.read` (``None`` for hunt formats).
    """

    name: str
    extensions: tuple[str, ...]
    loads: Callable[[str, str], Any]
    dumps: Callable[[Any], str] | None = None
    to_hunt: Callable[[Any], Any] | None = None


#: The built-in formats, in the order messages list them.
BUILTIN: tuple[Format, ...] = (
    Format("dat", (".dat",), lazy("dat_format", "loads"), lazy("dat_format", "dumps")),
    Format("dat-exp", (), lazy("dat_format", "loads"), lazy("dat_format", "dumps_exp")),
    Format("json", (".json",), lazy("json_format", "loads"), lazy("json_format", "dumps")),
    Format("tpplib", (".tpp",), lazy("tpplib_format", "loads"), None,
           lazy("tpplib_format", "to_hunt")),
    Format("graphml", (".graphml",), lazy("graphml_format", "loads"),
           lazy("graphml_format", "dumps")),
)

_FORMATS: dict[str, Format] = {f.name: f for f in BUILTIN}


def register_format(fmt: Format) -> Format:
    """Add a format to the registry (a plugin's; the built-in ones are in :data:`BUILTIN`)."""
    if fmt.name in _FORMATS:
        raise ValueError(f"format {fmt.name!r} is registered twice")
    _FORMATS[fmt.name] = fmt
    return fmt


def formats() -> dict[str, Format]:
    """The registered formats by name."""
    return dict(_FORMATS)


def detect(path: str | os.PathLike[str], fmt: str | None = None) -> Format:
    """The format named ``fmt``, or the one registered for the file's extension."""
    if fmt is not None:
        if fmt not in _FORMATS:
            raise FormatError(f"unknown format {fmt!r}; known formats: {', '.join(_FORMATS)}")
        return _FORMATS[fmt]
    name = Path(path).name.lower()
    for f in _FORMATS.values():
        if any(name.endswith(ext) for ext in f.extensions):
            return f
    known = ", ".join(e for f in _FORMATS.values() for e in f.extensions)
    raise FormatError(f"cannot tell the format from the extension; known: {known}", path=str(path))
