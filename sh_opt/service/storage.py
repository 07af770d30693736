"""Proof images on disk, named by their content.

An upload is streamed into a temporary file in the proofs folder while its SHA-256 and size
are computed; over the limit it is refused (413) as soon as the limit is passed, without
reading the rest. Its first bytes must be a PNG or JPEG signature (415). The file is fsync'd,
renamed to ``proofs/<sha256>.<png|jpg>`` and the folder fsync'd, all before the database row
that points to it is committed, and no client-given name or path ever reaches the disk. Two
uploads of the same picture share one file.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from .errors import ApiError

__all__ = ["StoredImage", "ImageWriter", "image_type", "image_path", "fsync_dir", "PNG_MAGIC",
           "JPEG_MAGIC"]

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
JPEG_MAGIC = b"\xff\xd8\xff"
_EXT = {"png": "png", "jpeg": "jpg"}


@dataclass(frozen=True)
class StoredImage:
    """A stored image: its hex SHA-256, ``"png"`` or ``"jpeg"``, and size in bytes."""

    sha256: str
    type: str
    size: int


def image_type(head: bytes) -> str | None:
    """``"png"`` or ``"jpeg"`` from the first bytes of a file, else ``None``."""
    if head.startswith(PNG_MAGIC):
        return "png"
    if head.startswith(JPEG_MAGIC):
        return "jpeg"
    return None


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
    """Write one upload chunk by chunk into the proofs folder (see the module docstring).

    Call :meth:`write` per chunk, then :meth:`finish` (fsync, rename to the hash) or
    :meth:`abort` (remove the temporary file). Errors are :class:`ApiError`: 413
    ``image_too_large`` as soon as more than ``limit`` bytes came, 415 ``unsupported_image``
    as soon as the first bytes are neither PNG nor JPEG, 422 ``empty_image`` for no bytes.
    """

    def __init__(self, proofs_dir: Path, limit: int) -> None:
        self.proofs_dir = Path(proofs_dir)
        self.proofs_dir.mkdir(parents=True, exist_ok=True)
        self.limit = limit
        self.size = 0
        self._head = b""
        self._digest = hashlib.sha256()
        fd, self._tmp = tempfile.mkstemp(dir=self.proofs_dir, prefix=".upload-")
        self._file = os.fdopen(fd, "wb")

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
        if len(self._head) < len(PNG_MAGIC):
            self._head += chunk[: len(PNG_MAGIC) - len(self._head)]
            if not (PNG_MAGIC.startswith(self._head[:8]) or self._head.startswith(JPEG_MAGIC)
                    or JPEG_MAGIC.startswith(self._head)):
                raise self._unsupported()
        self._digest.update(chunk)
        self._file.write(chunk)

    def finish(self, *, sync_dir: bool = True) -> StoredImage:
        """Make the file durable under its hash; return what was stored.

        ``sync_dir=False`` leaves the fsync of the folder (which makes the rename durable) to
        the caller: the group commit does it once per batch, before the commit.
        """
        try:
            if self.size == 0:
                raise ApiError(422, "empty_image", "the image is empty", field="image")
            kind = image_type(self._head)
            if kind is None:
                raise self._unsupported()
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
            sha = self._digest.hexdigest()
            final = image_path(self.proofs_dir, sha, kind)
            os.replace(self._tmp, final)
            if sync_dir:
                fsync_dir(final.parent)
            return StoredImage(sha, kind, self.size)
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Drop the partial upload."""
        if not self._file.closed:
            self._file.close()
        if os.path.exists(self._tmp):
            os.unlink(self._tmp)
