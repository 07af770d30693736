"""Streaming parse of a proof upload (``multipart/form-data``: ``object``, ``node``, ``image``).

FastAPI's ``UploadFile`` would spool the whole body before the handler runs; here the request
body is fed chunk by chunk into ``python-multipart``'s streaming parser and the image part
straight into an :class:`~sh_opt.service.storage.ImageWriter`, so an oversized image is refused
(413) once the limit is passed — or at once, from the ``Content-Length`` header — and a
non-image (415) after its first bytes. Text fields are capped at :data:`FIELD_LIMIT` bytes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ApiError
from .storage import ImageWriter, StoredImage

__all__ = ["ProofUpload", "read_proof_upload", "FIELD_LIMIT", "OVERHEAD"]

FIELD_LIMIT = 1024
"""Largest ``object`` / ``node`` field, in bytes."""

OVERHEAD = 64 * 1024
"""Allowance for the multipart framing and the text fields over the image limit."""


@dataclass
class ProofUpload:
    """The parsed fields and the stored image (``None`` if the request had no image part)."""

    fields: dict[str, str] = field(default_factory=dict)
    image: StoredImage | None = None


def _bad(message: str, fld: str | None = None) -> ApiError:
    return ApiError(422, "invalid_body", message, field=fld)


async def read_proof_upload(request: Any, proofs_dir: Path, limit: int) -> ProofUpload:
    """Parse the request body (see the module docstring).

    Raises
    ------
    ApiError
        422 for a body that is not ``multipart/form-data`` or lacks a part; 413/415 from the
        image writer.
    """
    from python_multipart.multipart import MultipartParser, parse_options_header
    from starlette.concurrency import run_in_threadpool

    ctype, params = parse_options_header(request.headers.get("content-type", ""))
    if ctype != b"multipart/form-data" or b"boundary" not in params:
        raise _bad("the body must be multipart/form-data with fields object, node and image")
    length = request.headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > limit + OVERHEAD:
        raise ApiError(413, "image_too_large",
                       f"the upload ({length} bytes) is larger than the limit of {limit} bytes",
                       field="image")

    result = ProofUpload()
    state: dict[str, Any] = {"name": None, "filename": None, "hdr": b"", "headers": {},
                             "buf": None, "writer": None, "error": None}

    def on_header_field(data: bytes, start: int, end: int) -> None:
        state["hdr"] += data[start:end]

    def on_header_value(data: bytes, start: int, end: int) -> None:
        key = state["hdr"].lower()
        state["headers"][key] = state["headers"].get(key, b"") + data[start:end]

    def on_header_end() -> None:
        state["hdr"] = b""

    def on_headers_finished() -> None:
        _, opts = parse_options_header(state["headers"].get(b"content-disposition", b""))
        name = opts.get(b"name", b"").decode("utf-8", "replace")
        state["name"] = name
        if name == "image":
            if result.image is not None or state["writer"] is not None:
                raise _bad("more than one image part", "image")
            state["writer"] = ImageWriter(proofs_dir, limit)
        else:
            state["buf"] = bytearray()

    def on_part_data(data: bytes, start: int, end: int) -> None:
        if state["name"] == "image":
            state["writer"].write(data[start:end])
        else:
            state["buf"] += data[start:end]
            if len(state["buf"]) > FIELD_LIMIT:
                raise _bad(f"field {state['name']!r} is longer than {FIELD_LIMIT} bytes",
                           state["name"])

    def on_part_end() -> None:
        if state["name"] != "image":
            try:
                result.fields[state["name"]] = bytes(state["buf"]).decode("utf-8")
            except UnicodeDecodeError:
                raise _bad(f"field {state['name']!r} is not UTF-8", state["name"]) from None
        state["headers"] = {}
        state["buf"] = None

    parser = MultipartParser(params[b"boundary"], {
        "on_header_field": on_header_field, "on_header_value": on_header_value,
        "on_header_end": on_header_end, "on_headers_finished": on_headers_finished,
        "on_part_data": on_part_data, "on_part_end": on_part_end,
    })
    try:
        async for chunk in request.stream():
            if chunk:
                parser.write(chunk)
        parser.finalize()
        writer = state["writer"]
        if writer is not None:
            state["writer"] = None
            result.image = await run_in_threadpool(writer.finish)
    except ApiError:
        raise
    except Exception as exc:  # the parser's own errors: a malformed body
        raise _bad(f"malformed multipart body: {type(exc).__name__}") from exc
    finally:
        if state["writer"] is not None:
            state["writer"].abort()
    return result
