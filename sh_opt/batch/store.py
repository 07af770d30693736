"""Atomic, resumable storage of batch results (Parquet or CSV).

A :class:`ResultStore` keeps three files next to each other, for ``--out results.parquet``:

``results.parquet``
    the results, rewritten as a whole through :func:`sh_opt._io.atomic_write` (a reader never
    sees a half-written file);
``.results.parquet.journal``
    an append-only journal: one JSON line per finished task with all of its rows, flushed and
    ``fsync``-ed before the task counts as finished. It is compacted into the results file
    every few seconds and at the end, then emptied;
``.results.parquet.run.json``
    the settings of the run (hunts, method, movement, time limit ...). A run with different
    settings refuses to resume into the same file, so a file never mixes settings silently.

After a crash (Ctrl-C, ``kill -9``, power loss) the next run with the same command reads the
results file and the journal, skips every row already stored, and re-runs only the tasks that
had not finished: no finished row is repeated and none is lost. A torn last journal line (the
crash hit during its write) is ignored; its task simply runs again. Rows with status
``"failed"`` are kept but do not count as done, so a new run retries them. An exclusive
``flock`` on the journal stops two runs from writing the same results at once.
"""

from __future__ import annotations

import io
import json
import math
import os
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

try:  # POSIX: an exclusive lock on the journal; elsewhere runs are not locked
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

from .._io import atomic_write
from . import schema

__all__ = ["ResultStore", "read_results", "SettingsMismatch", "SUFFIXES"]

SUFFIXES = (".parquet", ".csv")


class SettingsMismatch(ValueError):
    """The results file was made with other settings than this run's."""


def _suffix(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ValueError(
            f"results file {str(path)!r} must end in .parquet or .csv, not {suffix or 'nothing'!r}"
        )
    return suffix


def read_results(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Read a results file (Parquet or CSV) into a frame with the schema's dtypes.

    Raises
    ------
    ValueError
        If the file is not a results file (the message names it).
    """
    path = Path(path)
    if _suffix(path) == ".parquet":
        df = pd.read_parquet(path)
    else:
        df = pd.read_csv(
            path,
            dtype={c: t for c, t in schema.DTYPES.items() if t == "string"},
            keep_default_na=False,
            na_values={c: ["", "NaN", "nan"] for c, t in schema.DTYPES.items() if t == "float64"},
        )
    try:
        return schema.to_frame(df)
    except ValueError as exc:
        raise ValueError(f"{str(path)!r} is not a results file: {exc}") from None


def _encode(df: pd.DataFrame, suffix: str) -> bytes:
    if suffix == ".parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        return buf.getvalue()
    return df.to_csv(index=False).encode("utf-8")


def _key(row: Mapping[str, Any]) -> tuple[str, str, int]:
    return (str(row["instance"]), str(row["policy"]), int(row["seed"]))


def _plain(value: Any) -> Any:
    """A JSON-friendly scalar (numpy and pandas scalars become Python ones)."""
    if value is None or value is pd.NA:
        return None
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, float) and math.isnan(value):
        return None  # missing; infinities stay (JSON lines write them as Infinity)
    return value


class ResultStore:
    """Results of a batch run on disk, written as they finish and resumable after a crash.

    Parameters
    ----------
    path
        The results file, ``*.parquet`` or ``*.csv``.
    settings
        The run's settings (JSON-serialisable); a stored run with other settings is refused.
    compact_every_s
        The results file is rewritten at most this often while the run goes on (the journal
        holds every finished task in between), and always by :meth:`close`.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> with ResultStore(out, {"hunts": 10}) as store:
    ...     len(store.done)
    0
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        settings: Mapping[str, Any],
        *,
        compact_every_s: float = 2.0,
    ) -> None:
        self.path = Path(path)
        self.suffix = _suffix(self.path)
        self.settings = json.loads(json.dumps(dict(settings)))
        self.compact_every_s = compact_every_s
        folder = self.path.parent
        self.journal_path = folder / f".{self.path.name}.journal"
        self.settings_path = folder / f".{self.path.name}.run.json"
        self._rows: dict[tuple[str, str, int], dict[str, Any]] = {}
        self._fh: io.TextIOWrapper | None = None
        self._dirty = False
        self._last_compact = 0.0
        self.torn_lines = 0
        self._open()

    # ------------------------------------------------------------------ opening
    def _open(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.journal_path, "a+", encoding="utf-8")  # noqa: SIM115
        try:
            if fcntl is not None:
                fcntl.flock(self._fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            self._fh.close()
            self._fh = None
            raise ValueError(
                f"another run is writing {str(self.path)!r} (its journal is locked)"
            ) from None
        try:
            self._remove_stale_temporaries()
            if self.path.exists():
                for row in read_results(self.path).to_dict("records"):
                    self._rows[_key(row)] = {k: _plain(v) for k, v in row.items()}
            self._read_journal()
            self._check_settings()
        except BaseException:
            self.close(compact=False)
            raise
        if self._dirty:
            self.compact()

    def _check_settings(self) -> None:
        """Refuse other settings than the stored rows' (a file with no rows takes any)."""
        if self._rows and self.settings_path.exists():
            stored = json.loads(self.settings_path.read_text(encoding="utf-8"))
            # every key of either run: a setting only one of them has (policy objects'
            # settings) differs from the other's default just as much
            keys = sorted(set(stored) | set(self.settings))
            diff = {
                k: (stored.get(k), self.settings.get(k))
                for k in keys if stored.get(k) != self.settings.get(k)
            }
            if diff:
                what = ", ".join(f"{k}: stored {a!r}, now {b!r}" for k, (a, b) in diff.items())
                raise SettingsMismatch(
                    f"{str(self.path)!r} holds results made with other settings ({what}); "
                    "use another --out or delete the file to start afresh"
                )
        atomic_write(self.settings_path, json.dumps(self.settings, indent=2, sort_keys=True))

    def _remove_stale_temporaries(self) -> None:
        """Temporary files of an atomic write that a ``kill -9`` interrupted."""
        for name in (self.path.name, self.settings_path.name):
            for tmp in self.path.parent.glob(f".{name}.*.tmp"):
                tmp.unlink(missing_ok=True)

    def _read_journal(self) -> None:
        assert self._fh is not None
        self._fh.seek(0)
        lines = self._fh.read().splitlines()
        for line in lines:
            try:
                record = json.loads(line)
                rows = record["rows"]
            except (json.JSONDecodeError, KeyError, TypeError):
                self.torn_lines += 1  # a crash during the write of this line: the task reruns
                continue
            for row in rows:
                self._rows[_key(row)] = row
            self._dirty = True

    # ------------------------------------------------------------------ state
    @property
    def done(self) -> frozenset[tuple[str, str, int]]:
        """Keys ``(instance, policy, seed)`` of the stored rows that need not run again."""
        return frozenset(k for k, r in self._rows.items() if r.get("status") != "failed")

    def __len__(self) -> int:
        return len(self._rows)

    def frame(self, order: Sequence[tuple[str, str, int]] | None = None) -> pd.DataFrame:
        """All stored rows as a schema frame; ``order`` lists keys to put first, in order."""
        rows = self._rows
        keys: list[tuple[str, str, int]] = []
        if order is not None:
            seen: set[tuple[str, str, int]] = set()
            for k in order:
                if k in rows and k not in seen:
                    keys.append(k)
                    seen.add(k)
            keys += [k for k in rows if k not in seen]
        else:
            keys = list(rows)
        if not keys:
            return schema.empty_frame()
        return schema.to_frame([rows[k] for k in keys])

    # ------------------------------------------------------------------ writing
    def add(self, rows: Iterable[Mapping[str, Any]]) -> None:
        """Record the rows of one finished task (durably, before returning)."""
        if self._fh is None:
            raise ValueError(f"the result store {str(self.path)!r} is closed")
        plain = [{c: _plain(r[c]) for c in schema.COLUMNS} for r in rows]
        if not plain:
            return
        # memory first: an interrupt (Ctrl-C) anywhere below still leaves the rows to the
        # compaction that close() runs, which never drops a row the journal holds
        for row in plain:
            self._rows[_key(row)] = row
        self._dirty = True
        self._fh.seek(0, os.SEEK_END)
        self._fh.write(json.dumps({"rows": plain}) + "\n")
        self._fh.flush()
        os.fsync(self._fh.fileno())
        if time.monotonic() - self._last_compact >= self.compact_every_s:
            self.compact()

    def compact(self, order: Sequence[tuple[str, str, int]] | None = None) -> None:
        """Rewrite the results file atomically with every row, then empty the journal."""
        if self._fh is None:
            return
        atomic_write(self.path, _encode(self.frame(order), self.suffix))
        self._fh.truncate(0)
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._dirty = False
        self._last_compact = time.monotonic()

    def close(self, *, compact: bool = True, order: Sequence[tuple[str, str, int]] | None = None):
        """Compact (unless told not to), release the lock and remove the empty journal."""
        if self._fh is None:
            return
        try:
            if compact and (self._dirty or order is not None or not self.path.exists()):
                self.compact(order)
        finally:
            empty = self._fh.seek(0, os.SEEK_END) == 0
            self._fh.close()
            self._fh = None
            if empty:
                self.journal_path.unlink(missing_ok=True)

    def __enter__(self) -> ResultStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
