"""Instance file formats behind one registry (:mod:`sh_opt.formats.registry`).

``read(path, fmt=None)`` and ``write(instance, path, fmt=None)`` pick the format from ``fmt``
or from the file extension. A hunt format turns text into an :class:`~sh_opt.Instance` (parse
into a plain structure, then one builder, :meth:`Instance.from_dict`) and back.

:func:`read` always returns a hunt :class:`~sh_opt.Instance`: a file of another problem kind
(a TPPLIB ``.tpp``) is converted by its format's documented default conversion (for ``.tpp``:
:func:`sh_opt.tpp.to_hunt` with its defaults). The file's own object (the
:class:`~sh_opt.tpp.TPPInstance`) comes from :func:`read_raw`, or from
:func:`sh_opt.tpp.read_tpp`.

Every read is bounded (see :mod:`sh_opt._io`): a missing file, a folder, a FIFO or device and
a file over the read limit (256 MiB, ``$SH_OPT_MAX_READ_MB``, ``max_bytes=``) are refused at
once with a :class:`~sh_opt.errors.FormatError` naming the path.

Every file is decoded as strict UTF-8 by :func:`decode`, the same for every format (JSON,
``.dat``, ``.tpp``, GraphML): one leading UTF-8 byte-order mark is dropped on purpose (Python's
``json`` refuses one; Windows editors write one and it holds no content), a second one is
refused with the file and line 1, and the writers never write one
(``tests/formats/test_bom.py``). The ``loads`` functions take text already decoded.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from .._io import atomic_write, check_file, decode, read_text
from ..errors import FormatError, InstanceError
from .registry import BUILTIN, Format, detect, formats, register_format

if TYPE_CHECKING:
    from ..instance import Instance

__all__ = [
    "Format", "BUILTIN", "register_format", "formats", "read", "read_raw", "read_instance",
    "write", "detect", "decode",
]


def read_raw(
    path: str | os.PathLike[str], fmt: str | None = None, *, max_bytes: int | None = None
) -> Any:
    """Read a file into its format's own object (a hunt format: an Instance; ``.tpp``: a
    :class:`~sh_opt.tpp.TPPInstance`).

    Raises
    ------
    FormatError, InstanceError
        With the file, the line or field, and the offending value.
    """
    check_file(path, max_bytes=max_bytes)  # a missing file or a folder says so, first
    f = detect(path, fmt)
    source = str(path)
    text = read_text(path, max_bytes=max_bytes)
    try:
        return f.loads(text, source)
    except InstanceError as exc:
        raise exc.located(path=source) if exc.path is None else exc from None
    except RecursionError:
        raise FormatError("nested too deeply to read", path=source) from None


def read(
    path: str | os.PathLike[str], fmt: str | None = None, *, max_bytes: int | None = None
) -> Instance:
    """Read an instance file as a hunt :class:`~sh_opt.Instance`.

    Hunt formats are read as they are; a file of another problem kind (a TPPLIB ``.tpp``) is
    converted by its format's documented default conversion (for ``.tpp``:
    :func:`sh_opt.tpp.to_hunt` with its defaults: softmax over the 3 cheapest markets, beta
    1). For the TPP itself use :func:`sh_opt.tpp.read_tpp` (or :func:`read_raw`).

    Parameters
    ----------
    path
        The file.
    fmt
        Format name (default: from the extension; see :func:`formats`).
    max_bytes
        Read limit in bytes (default 256 MiB or ``$SH_OPT_MAX_READ_MB``).

    Raises
    ------
    FormatError, InstanceError
        With the file, the line or field, and the offending value.
    """
    from ..instance import Instance

    check_file(path, max_bytes=max_bytes)
    f = detect(path, fmt)
    obj = read_raw(path, f.name, max_bytes=max_bytes)
    if isinstance(obj, Instance):
        return obj
    if f.to_hunt is None:
        raise FormatError(f"a {f.name!r} file is not a scavenger hunt", path=str(path))
    try:
        return f.to_hunt(obj)
    except InstanceError as exc:
        raise exc.located(path=str(path)) if exc.path is None else exc from None


#: Deprecated alias of :func:`read` (which now always returns a hunt).
read_instance = read


def write(instance: Instance, path: str | os.PathLike[str], fmt: str | None = None) -> None:
    """Write an instance file atomically (a failed write leaves nothing behind)."""
    from ..instance import Instance

    if not isinstance(instance, Instance):
        raise FormatError(
            f"only a scavenger-hunt Instance can be written, got a {type(instance).__name__}"
            " (convert it first, e.g. sh_opt.tpp.to_hunt)", path=str(path),
        )
    f = detect(path, fmt)
    if f.dumps is None:
        raise FormatError(f"format {f.name!r} is read-only", path=str(path))
    atomic_write(path, f.dumps(instance))
