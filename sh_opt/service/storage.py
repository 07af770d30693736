"""Proof images on disk, named by their content.

An upload is collected while its SHA-256 and size are computed — in memory up to
:data:`SPILL_BYTES`, beyond that in a temporary file in the proofs folder; over the limit it
is refused (413) as soon as the limit is passed, without reading the rest. Its first bytes
must be a PNG header (signature and ``IHDR``) or a JPEG one (SOI and a marker), else 415 as
soon as they arrive. The file is written, fsync'd, renamed to ``proofs/<sha256>.<png|jpg>``
and the folder fsync'd, all before the database row that points to it is committed, and no
client-given name or path ever reaches the disk. Two uploads of the same picture share one
file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import ApiError

__all__ = ["StoredImage", "ImageWriter", "image_type", "could_be_image", "image_path", "fsync_dir",
           "PNG_MAGIC", "JPEG_MAGIC", "HEAD_BYTES", "SPILL_BYTES"]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
JPEG_MAGIC = b"\xff\xd8\xff"
PNG_IHDR = b"\x00\x00\x00\x0dIHDR"
"""What follows the PNG signature: the ``IHDR`` chunk's length (13) and type."""
HEAD_BYTES = len(PNG_MAGIC) + len(PNG_IHDR)
"""How many first bytes :func:`image_type` reads."""
SPILL_BYTES = 1024 * 1024
"""An upload larger than this is streamed into a temporary file instead of held in memory."""
_EXT = {"png": "png", "jpeg": "jpg"}


@dataclass(frozen=True)
class StoredImage:
    """A stored image: its hex SHA-256, ``"png"`` or ``"jpeg"``, and size in bytes."""

    sha256: str
    type: str
    size: int


def image_type(head: bytes) -> str | None:
    """``"png"`` or ``"jpeg"`` from the first bytes of a file (:data:`HEAD_BYTES`), else ``None``.

    A PNG starts with its signature and then its ``IHDR`` chunk (length 13); a JPEG with
    SOI (``FF D8``) and then a marker (``FF`` and a byte ``C0``-``FE``). This reads the
    header only, not the pixels: a file that passes is what it claims to be to a viewer that
    sniffs, and it is served back with its own type and ``nosniff``.
    """
    if head.startswith(PNG_MAGIC) and head[8:16] == PNG_IHDR:
        return "png"
    if head.startswith(JPEG_MAGIC) and len(head) >= 4 and 0xC0 <= head[3] <= 0xFE:
        return "jpeg"
    return None


def could_be_image(head: bytes) -> bool:
    """Whether the first bytes seen so far may still begin a PNG or JPEG header."""
    n = len(head)
    if n >= HEAD_BYTES:
        return image_type(head) is not None
    png = PNG_MAGIC + PNG_IHDR
    if head == png[:n]:
        return True
    return head[:3] == JPEG_MAGIC[:min(n, 3)] and (n < 4 or 0xC0 <= head[3] <= 0xFE)


def image_path(proofs_dir: Path, sha256: str, kind: str) -> Path:
    """Where the image with this hash and type is stored: ``proofs/<sha256>.<png|jpg>``."""
    if len(sha256) != 64 or any(c not in "0123456789abcdef" for c in sha256):
        raise ValueError(f"not a hex SHA-256: {sha256!r}")
    return Path(proofs_dir) / f"{sha256}.{_EXT[kind]}"


def fsync_dir(path: Path) -> None:
    """Make the renames into the folder ``path`` durable (fsync of the folder itself)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class ImageWriter:
    """Collect one upload chunk by chunk, then store it under its hash (module docstring).

    Call :meth:`write` per chunk, then :meth:`finish` (write, fsync, rename to the hash) or
    :meth:`abort` (drop it). An upload is held in memory up to :data:`SPILL_BYTES` and only
    then streamed into a temporary file in the proofs folder, so a typical proof costs no
    file until it is stored and nothing blocking runs while its body arrives. Errors are
    :class:`ApiError`: 413 ``image_too_large`` as soon as more than ``limit`` bytes came, 415
    ``unsupported_image`` as soon as the first bytes are not a PNG or JPEG header, 422
    ``empty_image`` for no bytes.
    """

    def __init__(self, proofs_dir: Path, limit: int) -> None:
        self.proofs_dir = Path(proofs_dir)
        self.limit = limit
        self.size = 0
        self._head = b""
        self._digest = hashlib.sha256()
        self._chunks: list[bytes] = []
        self._file: Any = None
        self._tmp: str | None = None

    @staticmethod
    def _unsupported() -> ApiError:
        return ApiError(415, "unsupported_image",
                        "the image is neither PNG nor JPEG by its content", field="image")

    def write(self, chunk: bytes) -> None:
        """Append a chunk (refusing as early as possible)."""
        self.size += len(chunk)
        if self.size > self.limit:
            raise ApiError(413, "image_too_large",
                           f"the image is larger than the limit of {self.limit} bytes",
                           field="image")
        if len(self._head) < HEAD_BYTES:
            self._head += chunk[: HEAD_BYTES - len(self._head)]
            if not could_be_image(self._head):
                raise self._unsupported()
        self._digest.update(chunk)
        if self._file is not None:
            self._file.write(chunk)
            return
        self._chunks.append(chunk)
        if self.size > SPILL_BYTES:  # a large picture: on to disk from here on
            self._open_tmp()
            for c in self._chunks:
                self._file.write(c)
            self._chunks = []

    def _open_tmp(self) -> None:
        self.proofs_dir.mkdir(parents=True, exist_ok=True)
        fd, self._tmp = tempfile.mkstemp(dir=self.proofs_dir, prefix=".upload-")
        self._file = os.fdopen(fd, "wb")

    def finish(self, *, sync_dir: bool = True) -> StoredImage:
        """Make the file durable under its hash; return what was stored (blocking: fsync).

        ``sync_dir=False`` leaves the fsync of the folder (which makes the rename durable) to
        the caller.
        """
        try:
            if self.size == 0:
                raise ApiError(422, "empty_image", "the image is empty", field="image")
            kind = image_type(self._head)
            if kind is None:
                raise self._unsupported()
            if self._file is None:
                self._open_tmp()
                self._file.write(b"".join(self._chunks))
                self._chunks = []
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            sha = self._digest.hexdigest()
            final = image_path(self.proofs_dir, sha, kind)
            os.replace(self._tmp, final)
            self._tmp = None
            if sync_dir:
                fsync_dir(final.parent)
            return StoredImage(sha, kind, self.size)
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop the partial upload."""
        self._chunks = []
        if self._file is not None and not self._file.closed:
            self._file.close()
        if self._tmp is not None and os.path.exists(self._tmp):
            os.unlink(self._tmp)
        self._tmp = None
