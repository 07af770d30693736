"""File input and output: bounded reads and atomic writes.

Reading (:func:`read_bytes`, :func:`read_text`) is bounded: the path is checked with
``os.stat`` *before* it is opened, so a folder, a FIFO, a device such as ``/dev/zero`` or a
socket is refused at once (nothing blocks, nothing grows), and a regular file larger than the
read limit is refused with its size and the way to raise the limit. The read itself is capped
too (a file that grows while it is read is refused, not read without end).

The read limit is :data:`DEFAULT_MAX_READ_BYTES` (256 MiB: a 1000-node cost matrix in JSON is
about 20 MB, the largest TPPLIB file 0.3 MB), overridden by the environment variable
``SH_OPT_MAX_READ_MB`` (a number of MiB) or per call by ``max_bytes=``.

Decoding (:func:`decode`) is strict UTF-8, and drops **one** leading byte-order mark on
purpose: Windows editors write one, it carries no content, and every format (JSON, ``.dat``,
``.tpp``, GraphML) then reads the same instance as without it (Python's own ``json.loads``
refuses a BOM in text; this reader is lenient there, deliberately). A second leading mark is
refused with the file and line 1, rather than left to garble the first field (a ``.tpp``
``NAME`` line would otherwise be silently ignored). The writers never write a BOM.

Writing (:func:`atomic_write`) goes through a temporary file in the target's folder and a
rename: nothing half-written is ever left behind.
"""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from pathlib import Path

from .errors import FormatError

__all__ = [
    "atomic_write", "check_file", "read_bytes", "read_text", "decode", "sha256_text",
    "max_read_bytes", "BOM", "DEFAULT_MAX_READ_BYTES", "MAX_READ_ENV",
]

#: The byte-order mark as text (U+FEFF): one leading mark is dropped by :func:`decode`.
BOM = "\ufeff"

#: Default read limit in bytes (256 MiB).
DEFAULT_MAX_READ_BYTES = 256 * 2**20
#: Environment variable overriding the read limit, in MiB (e.g. ``SH_OPT_MAX_READ_MB=1024``).
MAX_READ_ENV = "SH_OPT_MAX_READ_MB"

_KINDS = (
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def max_read_bytes() -> int:
    """The read limit in bytes: ``$SH_OPT_MAX_READ_MB`` MiB if set, else the default.

    Raises
    ------
    FormatError
        If the variable is set to something that is not a positive number.
    """
    raw = os.environ.get(MAX_READ_ENV)
    if raw is None or not raw.strip():
        return DEFAULT_MAX_READ_BYTES
    try:
        mb = float(raw)
    except ValueError:
        mb = float("nan")
    if not mb > 0 or mb == float("inf"):
        raise FormatError(f"{MAX_READ_ENV}={raw!r} is not a positive number of MiB")
    return int(mb * 2**20)


def _mib(n: int) -> str:
    return f"{n / 2**20:.4g} MiB"


def read_bytes(path: str | os.PathLike[str], *, max_bytes: int | None = None) -> bytes:
    """The content of a regular file, at most ``max_bytes`` long (default :func:`max_read_bytes`).

    Raises
    ------
    FormatError
        Naming the path: no such file, a folder, not a regular file (FIFO, device, socket),
        larger than the limit, or unreadable (permission).
    """
    source = str(path)
    limit = check_file(path, max_bytes=max_bytes)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except PermissionError:
        raise FormatError("permission denied", path=source) from None
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=source) from None
    with os.fdopen(fd, "rb") as fh:
        _check_kind(os.fstat(fh.fileno()), source, limit)  # the same file we stat-ed
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise FormatError(f"the file grew beyond the read limit of {_mib(limit)} while it was "
                          f"read; raise it with max_bytes= or ${MAX_READ_ENV}", path=source)
    return data


def check_file(path: str | os.PathLike[str], *, max_bytes: int | None = None) -> int:
    """Check, without opening it, that ``path`` is a regular file within the read limit;
    return the limit in bytes.

    Raises
    ------
    FormatError
        As :func:`read_bytes`.
    """
    source = str(path)
    limit = max_read_bytes() if max_bytes is None else int(max_bytes)
    try:
        st = os.stat(path)
    except (FileNotFoundError, NotADirectoryError):
        raise FormatError("no such file", path=source) from None
    except PermissionError:
        raise FormatError("permission denied", path=source) from None
    except OSError as exc:
        raise FormatError(f"cannot read: {exc.strerror or exc}", path=source) from None
    _check_kind(st, source, limit)
    return limit


def _check_kind(st: os.stat_result, source: str, limit: int) -> None:
    if stat.S_ISDIR(st.st_mode):
        raise FormatError("is a folder, not an instance file", path=source)
    if not stat.S_ISREG(st.st_mode):
        kind = next((what for test, what in _KINDS if test(st.st_mode)), "not a regular file")
        raise FormatError(f"is {kind}, not a regular file; only regular files are read",
                          path=source)
    if st.st_size > limit:
        raise FormatError(f"the file has {st.st_size} bytes ({_mib(st.st_size)}), more than the "
                          f"read limit of {_mib(limit)}; raise it with max_bytes= or "
                          f"${MAX_READ_ENV}", path=source)


def decode(data: bytes, source: str) -> str:
    r"""Strict UTF-8 decoding; a bad byte is reported with its line and value.

    One leading byte-order mark (which some Windows editors write) is dropped on purpose; a
    second one right after it is refused (nothing would read it as text), as is a NUL byte
    (UTF-16 text, a binary file).

    Examples
    --------
    >>> decode(b"\xef\xbb\xbf[map]", "a.dat")
    '[map]'
    >>> decode(b"\xef\xbb\xbf" * 2 + b"[map]", "a.dat")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    sh_opt.errors.FormatError: a.dat:1: a second byte-order mark (U+FEFF) at offset 3: ...
    """
    try:
        text = data.decode("utf-8").removeprefix(BOM)
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise FormatError(
            f"byte 0x{data[exc.start]:02x} at offset {exc.start} is not valid UTF-8",
            path=source,
            line=line,
        ) from None
    if text.startswith(BOM):
        raise FormatError("a second byte-order mark (U+FEFF) at offset 3: one leading mark is "
                          "dropped, a repeated one is not", path=source, line=1)
    if "\x00" in text:  # valid UTF-8, but no text file holds NUL: UTF-16 or binary
        at = data.index(b"\x00")
        raise FormatError(f"NUL byte at offset {at}: not a UTF-8 text file (UTF-16? binary?)",
                          path=source, line=data[:at].count(b"\n") + 1)
    return text


def read_text(path: str | os.PathLike[str], *, max_bytes: int | None = None) -> str:
    """:func:`read_bytes` then :func:`decode` (strict UTF-8)."""
    return decode(read_bytes(path, max_bytes=max_bytes), str(path))


def sha256_text(text: str) -> str:
    """SHA-256 (hex) of a text's UTF-8 bytes: for a file read by :func:`read_text`, the hash
    of the file (``sha256sum``), unless it began with a byte-order mark."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def atomic_write(path: str | os.PathLike[str], data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename.

    Either the whole new content is there afterwards or the old file (or no file) is.
    """
    path = Path(path)
    mode = "wb" if isinstance(data, bytes) else "w"
    if path.is_dir():
        raise IsADirectoryError(f"cannot write {str(path)!r}: it is a folder")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: no folder {str(folder)!r}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, mode, **({} if mode == "wb" else {"encoding": "utf-8"})) as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
