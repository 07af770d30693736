"""Instance file formats behind one registry.

``read(path, fmt=None)`` and ``write(instance, path, fmt=None)`` pick the format from ``fmt``
or from the file extension. A format turns text into an :class:`~sh_opt.Instance` (parse into
a plain structure, then one builder, :meth:`Instance.from_dict`) and back.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._io import atomic_write
from ..errors import FormatError, InstanceError
from ..instance import Instance

__all__ = [
    "Format", "register_format", "formats", "read", "read_instance", "write", "detect", "decode",
]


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
        ``loads(text, source) -> Instance``; ``source`` names the file in error messages.
        (A format of another problem kind may return its own object: ``.tpp`` gives a
        :class:`sh_opt.tpp.TPPInstance`, which :func:`sh_opt.tpp.to_hunt` converts.)
    dumps
        ``dumps(instance) -> str``, or ``None`` for a read-only format.
    to_hunt
        For a format of another problem kind: ``to_hunt(obj) -> Instance``, the documented
        default conversion used by :func:`read_instance` (``None`` for hunt formats).
    """

    name: str
    extensions: tuple[str, ...]
    loads: Callable[[str, str], Any]
    dumps: Callable[[Instance], str] | None = None
    to_hunt: Callable[[Any], Instance] | None = None


_FORMATS: dict[str, Format] = {}


def register_format(fmt: Format) -> Format:
    """Add a format to the registry."""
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


def decode(data: bytes, source: str) -> str:
    """Strict UTF-8 decoding; a bad byte is reported with its line and value.

    A leading byte-order mark (which some Windows editors write) is dropped.
    """
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise FormatError(
            f"byte 0x{data[exc.start]:02x} at offset {exc.start} is not valid UTF-8",
            path=source,
            line=line,
        ) from None


def read(path: str | os.PathLike[str], fmt: str | None = None) -> Instance | Any:
    """Read an instance file.

    Raises
    ------
    InstanceError
        With the file, the line or field, and the offending value.
    """
    f = detect(path, fmt)
    source = str(path)
    text = decode(Path(path).read_bytes(), source)
    try:
        return f.loads(text, source)
    except InstanceError as exc:
        raise exc.located(path=source) if exc.path is None else exc from None


def read_instance(path: str | os.PathLike[str], fmt: str | None = None) -> Instance:
    """Read a file as a hunt :class:`~sh_opt.Instance`.

    Hunt formats are read as they are; a file of another problem kind (a TPPLIB ``.tpp``) is
    converted by its format's documented default conversion (for ``.tpp``:
    :func:`sh_opt.tpp.to_hunt` with its defaults). Every command that needs a hunt uses this.
    """
    f = detect(path, fmt)
    obj = read(path, f.name)
    if isinstance(obj, Instance):
        return obj
    if f.to_hunt is None:
        raise FormatError(f"a {f.name!r} file is not a scavenger hunt", path=str(path))
    try:
        return f.to_hunt(obj)
    except InstanceError as exc:
        raise exc.located(path=str(path)) if exc.path is None else exc from None


def write(instance: Instance, path: str | os.PathLike[str], fmt: str | None = None) -> None:
    """Write an instance file atomically (a failed write leaves nothing behind)."""
    if not isinstance(instance, Instance):
        raise FormatError(
            f"only a scavenger-hunt Instance can be written, got a {type(instance).__name__}"
            " (convert it first, e.g. sh_opt.tpp.to_hunt)", path=str(path),
        )
    f = detect(path, fmt)
    if f.dumps is None:
        raise FormatError(f"format {f.name!r} is read-only", path=str(path))
    atomic_write(path, f.dumps(instance))


from . import dat_format, json_format, tpplib_format  # noqa: E402,F401  (registers the formats)
