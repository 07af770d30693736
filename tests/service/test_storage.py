"""The image collector: in memory up to SPILL_BYTES, on disk beyond; same file either way."""

from __future__ import annotations

import hashlib

import pytest

from sh_opt.service.errors import ApiError
from sh_opt.service.storage import SPILL_BYTES, ImageWriter, image_path

from ._svc import png


@pytest.mark.parametrize("extra", [0, SPILL_BYTES + 1], ids=["in-memory", "spilled"])
def test_small_and_large_pictures_are_stored_alike(tmp_path, extra):
    """A picture fed in uneven chunks is stored as proofs/<sha256>.png with exactly its bytes,
    whether it stayed in memory or went to a temporary file; no temporary file is left."""
    data = png("s") + b"\0" * extra
    w = ImageWriter(tmp_path, limit=10 * SPILL_BYTES)
    for i in range(0, len(data), 70_001):
        w.write(data[i:i + 70_001])
    assert (w._file is not None) == (extra > 0)  # spilled exactly when over SPILL_BYTES
    stored = w.finish()
    assert (stored.sha256, stored.type, stored.size) == (
        hashlib.sha256(data).hexdigest(), "png", len(data))
    assert [p.name for p in tmp_path.iterdir()] == [f"{stored.sha256}.png"]
    assert image_path(tmp_path, stored.sha256, "png").read_bytes() == data


def test_an_aborted_or_refused_picture_leaves_nothing(tmp_path):
    """Abort after spilling removes the temporary file; 413 past the limit, 415 for a text."""
    w = ImageWriter(tmp_path, limit=4 * SPILL_BYTES)
    w.write(png("a") + b"\0" * (SPILL_BYTES + 10))
    assert any(tmp_path.iterdir())
    w.abort()
    assert not any(tmp_path.iterdir())
    w = ImageWriter(tmp_path, limit=100)
    with pytest.raises(ApiError) as err:
        w.write(png("b") + b"\0" * 100)
    assert err.value.status == 413
    with pytest.raises(ApiError) as err:
        ImageWriter(tmp_path, limit=100).write(b"#!/bin/sh\n")
    assert err.value.status == 415
    assert not any(tmp_path.iterdir())


def test_an_empty_picture_is_422(tmp_path):
    """No bytes at all: 422 empty_image, nothing stored."""
    with pytest.raises(ApiError) as err:
        ImageWriter(tmp_path, limit=100).finish()
    assert (err.value.status, err.value.code) == (422, "empty_image")
    assert not tmp_path.exists() or not any(tmp_path.iterdir())
