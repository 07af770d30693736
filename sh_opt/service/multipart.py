"""An incremental ``multipart/form-data`` parser (RFC 7578) that searches with ``bytes.find``.

The proof upload is three small parts (``object``, ``node``, ``image``). ``python-multipart``'s
parser walks the headers byte by byte in Python and calls back per piece, which was a tenth of
the server's CPU per proof; this one keeps one buffer and finds the part delimiter
``CRLF--boundary`` and the end of each header block with ``bytes.find`` (C speed), so a small
upload costs a handful of calls however it was chunked. It still streams: part data goes to
the part's sink as it arrives (only the last ``len(delimiter) - 1`` bytes are held back, since
they may begin a delimiter), so the caller can refuse an oversized or non-image part after its
first chunk. Header values are parsed with ``python-multipart``'s ``parse_options_header``
(quoted names with ``;`` in them and the like).

Limits: a preamble longer than :data:`MAX_PREAMBLE` or a part's header block longer than
:data:`MAX_HEADERS` is malformed; a body that ends before the closing delimiter is malformed.
Every refusal is :class:`MultipartError` with what was wrong.
"""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["MultipartError", "MultipartReader", "Part", "MAX_HEADERS", "MAX_PREAMBLE"]

MAX_HEADERS = 8 * 1024
"""Longest header block of one part, in bytes."""

MAX_PREAMBLE = 1024
"""Longest text before the first delimiter, in bytes."""

_PREAMBLE, _HEADERS, _DATA, _AFTER, _END = range(5)


class MultipartError(ValueError):
    """The body is not well-formed ``multipart/form-data``."""


class Part:
    """The headers of one part: its lower-cased header names and the disposition's params.

    Attributes
    ----------
    headers
        ``{lower-case name: value}`` (bytes).
    name, filename
        From ``Content-Disposition: form-data; name="..."; filename="..."`` (``None`` if
        absent), decoded as UTF-8.
    """

    __slots__ = ("headers", "name", "filename")

    def __init__(self, headers: dict[bytes, bytes]) -> None:
        from python_multipart.multipart import parse_options_header

        self.headers = headers
        kind, params = parse_options_header(headers.get(b"content-disposition", b""))
        if kind != b"form-data":
            raise MultipartError("a part without 'Content-Disposition: form-data'")
        name = params.get(b"name")
        filename = params.get(b"filename")
        self.name = None if name is None else name.decode("utf-8", "replace")
        self.filename = None if filename is None else filename.decode("utf-8", "replace")


def _parse_headers(block: bytes) -> dict[bytes, bytes]:
    headers: dict[bytes, bytes] = {}
    for line in block.split(b"\r\n"):
        if not line:
            continue
        name, sep, value = line.partition(b":")
        if not sep or not name.strip():
            raise MultipartError(f"a malformed part header line {line[:60]!r}")
        headers[name.strip().lower()] = value.strip()
    return headers


class MultipartReader:
    """Feed the body with :meth:`write`, then call :meth:`close`.

    Parameters
    ----------
    boundary
        The ``boundary`` parameter of the request's ``Content-Type`` (bytes).
    on_part
        Called with each :class:`Part` when its headers are complete; returns the sink that
        receives the part's data (``sink(chunk)``, any number of calls).
    on_part_end
        Called after the last data of each part.
    """

    def __init__(self, boundary: bytes, on_part: Callable[[Part], Callable[[bytes], None]],
                 on_part_end: Callable[[], None]) -> None:
        if not boundary or len(boundary) > 200:
            raise MultipartError(f"a boundary of {len(boundary)} bytes (1 to 200 expected)")
        self._first = b"--" + boundary
        self._delim = b"\r\n--" + boundary
        self._keep = len(self._delim) - 1
        self._on_part = on_part
        self._on_part_end = on_part_end
        self._sink: Callable[[bytes], None] | None = None
        self._buf = bytearray()
        self._state = _PREAMBLE

    def write(self, chunk: bytes) -> None:
        """Parse the next chunk of the body (any size, split anywhere)."""
        self._buf += chunk
        buf = self._buf
        pos = 0
        while True:
            state = self._state
            if state == _DATA:
                i = buf.find(self._delim, pos)
                if i < 0:  # all but a possible delimiter prefix at the end is data
                    cut = max(pos, len(buf) - self._keep)
                    if cut > pos:
                        self._sink(bytes(buf[pos:cut]))
                        pos = cut
                    break
                if i > pos:
                    self._sink(bytes(buf[pos:i]))
                self._on_part_end()
                self._sink = None
                pos = i + len(self._delim)
                self._state = _AFTER
            elif state == _AFTER:  # after a delimiter: CRLF (next part) or -- (the end)
                if len(buf) - pos < 2:
                    break
                tail = bytes(buf[pos:pos + 2])
                if tail == b"--":
                    self._state = _END
                    pos = len(buf)  # the epilogue is ignored
                    break
                if tail != b"\r\n":
                    raise MultipartError("a part delimiter is not followed by CRLF or '--'")
                pos += 2
                self._state = _HEADERS
            elif state == _HEADERS:
                i = buf.find(b"\r\n\r\n", pos)
                if i < 0:
                    if len(buf) - pos > MAX_HEADERS:
                        raise MultipartError(f"a part's headers are longer than {MAX_HEADERS} "
                                             "bytes")
                    break
                if i - pos > MAX_HEADERS:
                    raise MultipartError(f"a part's headers are longer than {MAX_HEADERS} bytes")
                part = Part(_parse_headers(bytes(buf[pos:i])))
                self._sink = self._on_part(part)
                pos = i + 4
                self._state = _DATA
            elif state == _PREAMBLE:
                i = buf.find(self._first, pos)
                if i < 0:
                    if len(buf) - pos > MAX_PREAMBLE + len(self._first):
                        raise MultipartError("no multipart delimiter at the start of the body")
                    break
                if i - pos > MAX_PREAMBLE:
                    raise MultipartError("no multipart delimiter at the start of the body")
                pos = i + len(self._first)
                self._state = _AFTER
            else:  # _END: ignore the epilogue
                pos = len(buf)
                break
        del buf[:pos]

    def close(self) -> None:
        """The body ended: it must have ended with the closing delimiter."""
        if self._state != _END:
            raise MultipartError("the body ended before the closing multipart delimiter")
