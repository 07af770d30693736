"""Output paths checked before any work: a command whose ``--out`` cannot be written fails at
once (exit 2, one line, nothing printed or written), not after minutes of solving."""

from __future__ import annotations

from pathlib import Path

__all__ = ["check_out"]


def check_out(*paths: str | None) -> None:
    """Raise what :func:`sh_opt._io.atomic_write` would raise for each given path (a folder,
    or no folder to write in); ``None`` (option not given) is skipped."""
    for text in paths:
        if not text:
            continue
        path = Path(text)
        if path.is_dir():
            raise IsADirectoryError(f"cannot write {text!r}: it is a folder")
        folder = path.parent if str(path.parent) else Path(".")
        if not folder.is_dir():
            raise FileNotFoundError(f"cannot write {text!r}: no folder {str(folder)!r}")
