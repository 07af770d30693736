"""Streaming parse of a proof upload (``multipart/form-data``: ``object``, ``node``, ``image``).

FastAPI's ``UploadFile`` would spool the whole body before the handler runs; here the request
body is fed chunk by chunk into the streaming parser of :mod:`sh_opt.service.multipart` and the
image part straight into an :class:`~sh_opt.service.storage.ImageWriter`, so an oversized image
is refused (413) once the limit is passed — or at once, from the ``Content-Length`` header —
and a non-image (415) after its first bytes. Text fields are capped at :data:`FIELD_LIMIT`
bytes. Storing the image (fsync) is left to the caller, in a worker thread.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ApiError
from .multipart import MultipartError, MultipartReader, Part
from .storage import ImageWriter

__all__ = ["ProofUpload", "read_proof_upload", "parse_boundary", "check_length", "FIELD_LIMIT",
           "OVERHEAD"]

FIELD_LIMIT = 1024
"""Largest ``object`` / ``node`` field, in bytes."""

OVERHEAD = 64 * 1024
"""Allowance for the multipart framing and the text fields over the image limit."""


@dataclass
class ProofUpload:
    """The parsed fields and the image, not yet stored (``None`` if there was no image part)."""

    fields: dict[str, str] = field(default_factory=dict)
    writer: ImageWriter | None = None


def _bad(message: str, fld: str | None = None) -> ApiError:
    return ApiError(422, "invalid_body", message, field=fld)


def parse_boundary(content_type: str) -> bytes:
    """The boundary of a ``multipart/form-data`` content type (422 for anything else)."""
    from python_multipart.multipart import parse_options_header

    ctype, params = parse_options_header(content_type)
    if ctype != b"multipart/form-data" or not params.get(b"boundary"):
        raise _bad("the body must be multipart/form-data with fields object, node and image")
    return params[b"boundary"]


def check_length(headers: Any, limit: int) -> None:
    """413 at once for a ``Content-Length`` over the limit (before any byte is read)."""
    length = headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > limit + OVERHEAD:
        raise ApiError(413, "image_too_large",
                       f"the upload ({length} bytes) is larger than the limit of {limit} bytes",
                       field="image")


async def read_proof_upload(request: Any, proofs_dir: Path, limit: int, *,
                            boundary: bytes | None = None) -> ProofUpload:
    """Parse the request body into fields and an image still to be stored.

    ``result.writer`` holds the image (call its ``finish`` in a thread: it fsyncs). Nothing
    touches the disk here unless the image is larger than
    :data:`~sh_opt.service.storage.SPILL_BYTES`.

    Raises
    ------
    ApiError
        422 for a body that is not ``multipart/form-data``, is malformed, has a text field
        over :data:`FIELD_LIMIT` or two images; 413/415 from the image writer.
    """
    if boundary is None:
        boundary = parse_boundary(request.headers.get("content-type", ""))
        check_length(request.headers, limit)
    result = ProofUpload()
    current: dict[str, Any] = {"name": None, "buf": None}

    def on_part(part: Part) -> Any:
        name = part.name or ""
        current["name"] = name
        if name == "image":
            if result.writer is not None:
                raise _bad("more than one image part", "image")
            result.writer = ImageWriter(proofs_dir, limit)
            return result.writer.write
        buf = current["buf"] = bytearray()

        def _field(data: bytes) -> None:
            buf.extend(data)
            if len(buf) > FIELD_LIMIT:
                raise _bad(f"field {name!r} is longer than {FIELD_LIMIT} bytes", name)

        return _field

    def on_part_end() -> None:
        name = current["name"]
        if name != "image":
            try:
                result.fields[name] = bytes(current["buf"]).decode("utf-8")
            except UnicodeDecodeError:
                raise _bad(f"field {name!r} is not UTF-8", name) from None
        current["buf"] = None

    try:
        reader = MultipartReader(boundary, on_part, on_part_end)
        async for chunk in request.stream():
            if chunk:
                reader.write(chunk)
        reader.close()
    except MultipartError as exc:
        if result.writer is not None:
            result.writer.abort()
        raise _bad(f"malformed multipart body: {exc}") from None
    except BaseException:
        if result.writer is not None:
            result.writer.abort()
        raise
    return result
