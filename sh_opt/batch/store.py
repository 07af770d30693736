"""Atomic, resumable storage of batch results (Parquet or CSV), keyed by instance content.

A :class:`ResultStore` keeps three files next to each other, for ``--out results.parquet``:

``results.parquet``
    the results, rewritten as a whole through :func:`sh_opt._io.atomic_write` (a reader never
    sees a half-written file);
``.results.parquet.journal``
    an append-only journal: one JSON line per finished task with all of its rows, flushed and
    ``fsync``-ed before the task counts as finished. It is compacted into the results file
    every few seconds and at the end, then emptied;
``.results.parquet.run.json``
    the settings of the run that change a number (n_hunts, method, movement, time limit,
    bound, and each policy's ``get_params()``). A run with different settings refuses to
    resume into the same file, so a file never mixes settings silently; the seed is part of
    each row's key instead, and a policy not stored yet adds its settings.

A row is keyed by ``(instance_hash, policy, seed)`` (:data:`sh_opt.batch.schema.KEY`): the
instance's *content*, not its path. So the same file under another spelling or in another
folder is found and not recomputed, and a file whose content changed is recomputed, its old
rows (labelled with its path, but of another content) removed from the file and reported by
:meth:`ResultStore.replace_stale`.

After a crash (Ctrl-C, ``kill -9``, power loss) the next run with the same command reads the
results file and the journal, skips every row already stored, and re-runs only the tasks that
had not finished: no finished row is repeated and none is lost. A torn *last* journal line (no
final newline: the crash hit during its write) is dropped and counted (``torn_lines``); its
task simply runs again. Any other damage (a line that is not JSON, a row with missing keys or
wrong types) is a :class:`JournalError` naming the journal, the line and the way out
(``--restart``). Rows with status ``"failed"`` are kept but do not count as done, so a new run
retries them. An exclusive ``flock`` on the journal stops two runs from writing the same
results at once; a read-only results file is refused, not replaced.
"""

from __future__ import annotations

import io
import json
import math
import os
import stat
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

__all__ = ["ResultStore", "read_results", "SettingsMismatch", "JournalError", "SUFFIXES"]

SUFFIXES = (".parquet", ".csv")

Key = tuple[str, str, int]

#: Columns of results files written before the rows were keyed by content (sh_opt 0.1).
_OLD_SCHEMA = ("solve_time_s",)


class SettingsMismatch(ValueError):
    """The results file was made with other settings than this run's."""


class JournalError(ValueError):
    """The journal (or the results file) of a store is damaged; the message says how to go on."""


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
    try:
        if _suffix(path) == ".parquet":
            df = pd.read_parquet(path)
        else:
            df = pd.read_csv(
                path,
                dtype={c: t for c, t in schema.DTYPES.items() if t == "string"},
                keep_default_na=False,
                na_values={c: ["", "NaN", "nan"] for c, t in schema.DTYPES.items()
                           if t in ("float64", "string") and c != "instance"},
            )
    except (OSError, ValueError) as exc:
        if isinstance(exc, (FileNotFoundError, PermissionError, IsADirectoryError)):
            raise
        raise ValueError(f"{str(path)!r} is not a results file: {exc}") from None
    except Exception as exc:  # pyarrow's own errors on a damaged file
        raise ValueError(f"{str(path)!r} is not a results file: {exc}") from None
    if any(c in df.columns for c in _OLD_SCHEMA):
        raise ValueError(
            f"{str(path)!r} holds results of an older sh_opt (rows keyed by path, column "
            "solve_time_s); use another --out, or --restart to recompute them into it"
        )
    try:
        return schema.to_frame(df)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{str(path)!r} is not a results file: {exc}") from None


def _encode(df: pd.DataFrame, suffix: str) -> bytes:
    if suffix == ".parquet":
        buf = io.BytesIO()
        df.to_parquet(buf, index=False)
        return buf.getvalue()
    return df.to_csv(index=False).encode("utf-8")


def _key(row: Mapping[str, Any]) -> Key:
    return (str(row["instance_hash"]), str(row["policy"]), int(row["seed"]))


def _plain(value: Any) -> Any:
    """A JSON-friendly scalar (numpy and pandas scalars become Python ones)."""
    if value is None or value is pd.NA:
        return None
    if hasattr(value, "item"):
        value = value.item()
    if isinstance(value, str):
        return str(value)  # a StrEnum member as its plain value
    if isinstance(value, float) and math.isnan(value):
        return None  # missing; infinities stay (JSON lines write them as Infinity)
    return value


def _merge_settings(stored: Mapping[str, Any], new: Mapping[str, Any]) -> tuple[dict, list]:
    """(merged settings, differences): every key must agree, except ``policies``, where a
    policy either run lacks simply adds its settings."""
    diff = []
    for k in sorted(set(stored) | set(new)):
        if k == "policies":
            continue
        if stored.get(k) != new.get(k):
            diff.append(f"{k}: stored {stored.get(k)!r}, now {new.get(k)!r}")
    merged = dict(new)
    pols = dict(stored.get("policies") or {})
    for name, params in (new.get("policies") or {}).items():
        if name in pols and pols[name] != params:
            diff.append(f"policies: stored {name} {pols[name]!r}, now {params!r}")
        pols.setdefault(name, params)
    if pols:
        merged["policies"] = pols
    return merged, diff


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
    restart
        Discard the stored results, journal and settings first (the way out of a damaged
        journal or of other settings).

    Raises
    ------
    ValueError
        For a file that is no results file, a read-only results file, or a journal locked by
        another run; :class:`SettingsMismatch` and :class:`JournalError` are ValueErrors too.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "r.csv"
    >>> with ResultStore(out, {"n_hunts": 10}) as store:
    ...     len(store.done)
    0
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        settings: Mapping[str, Any],
        *,
        compact_every_s: float = 2.0,
        restart: bool = False,
    ) -> None:
        self.path = Path(path)
        self.suffix = _suffix(self.path)
        self.settings = json.loads(json.dumps(dict(settings)))
        self.compact_every_s = compact_every_s
        folder = self.path.parent
        self.journal_path = folder / f".{self.path.name}.journal"
        self.settings_path = folder / f".{self.path.name}.run.json"
        self._rows: dict[Key, dict[str, Any]] = {}
        self._fh: io.TextIOWrapper | None = None
        self._dirty = False
        self._last_compact = 0.0
        self.torn_lines = 0
        self._open(restart)

    # ------------------------------------------------------------------ opening
    def _open(self, restart: bool) -> None:
        if self.path.is_dir():
            raise ValueError(f"results file {str(self.path)!r} is a folder")
        if self.path.exists() and (not os.access(self.path, os.W_OK)
                                   or not self.path.stat().st_mode & stat.S_IWUSR):
            # (the mode too: root may write anything, but a file made read-only says "keep")
            raise ValueError(
                f"results file {str(self.path)!r} is read-only: make it writable "
                "(chmod u+w) or choose another --out; it was left as it is"
            )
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
            if restart:
                self._fh.truncate(0)
                self.path.unlink(missing_ok=True)
                self.settings_path.unlink(missing_ok=True)
            self._remove_stale_temporaries()
            if self.path.exists():
                try:
                    frame = read_results(self.path)
                except ValueError as exc:
                    raise JournalError(f"{exc} (or rerun with --restart to replace it)"
                                       if "--restart" not in str(exc) else str(exc)) from None
                for row in frame.to_dict("records"):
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
        merged = self.settings
        if self._rows and self.settings_path.exists():
            try:
                stored = json.loads(self.settings_path.read_text(encoding="utf-8"))
                if not isinstance(stored, dict):
                    raise ValueError("not a JSON object")
            except ValueError as exc:
                raise JournalError(
                    f"{str(self.settings_path)!r}: the run's settings are unreadable ({exc}); "
                    "rerun with --restart to start afresh"
                ) from None
            merged, diff = _merge_settings(stored, self.settings)
            if diff:
                raise SettingsMismatch(
                    f"{str(self.path)!r} holds results made with other settings "
                    f"({'; '.join(diff)}); use another --out, or --restart to discard them"
                )
        self.settings = merged
        atomic_write(self.settings_path, json.dumps(merged, indent=2, sort_keys=True))

    def _remove_stale_temporaries(self) -> None:
        """Temporary files of an atomic write that a ``kill -9`` interrupted."""
        for name in (self.path.name, self.settings_path.name):
            for tmp in self.path.parent.glob(f".{name}.*.tmp"):
                tmp.unlink(missing_ok=True)

    def _damaged(self, line_no: int, problem: str) -> JournalError:
        return JournalError(
            f"{str(self.journal_path)!r}, line {line_no}: {problem}. The journal holds the "
            f"finished tasks not yet compacted into {str(self.path)!r} and is damaged: rerun "
            f"with --restart to discard the stored results and start afresh (or delete the "
            "journal to keep only the rows of the results file)"
        )

    def _read_journal(self) -> None:
        assert self._fh is not None
        self._fh.seek(0)
        text = self._fh.read()
        lines = text.split("\n")
        torn = lines.pop()  # "" after a final newline; else a line cut by a crash
        if torn:
            self.torn_lines += 1  # its task reruns
        for n, line in enumerate(lines, 1):
            try:
                record = json.loads(line)
            except json.JSONDecodeError as exc:
                raise self._damaged(n, f"not JSON ({exc.msg} at column {exc.colno})") from None
            if not isinstance(record, dict) or not isinstance(record.get("rows"), list):
                raise self._damaged(n, 'not a record {"rows": [...]}')
            for row in record["rows"]:
                problem = schema.record_problem(row)
                if problem is not None:
                    raise self._damaged(n, problem)
            for row in record["rows"]:
                self._rows[_key(row)] = row
            self._dirty = True
        if torn:
            # the torn line goes now: later appends must not extend it into a damaged line
            self._dirty = True

    # ------------------------------------------------------------------ state
    @property
    def done(self) -> frozenset[Key]:
        """Keys ``(instance_hash, policy, seed)`` of the stored rows that need not run again."""
        return frozenset(k for k, r in self._rows.items() if r.get("status") != "failed")

    def __len__(self) -> int:
        return len(self._rows)

    def label_of(self, instance_hash: str) -> str | None:
        """The label a content is stored under (the first one found), or ``None``."""
        for (h, _, _), row in self._rows.items():
            if h == instance_hash:
                return str(row["instance"])
        return None

    def replace_stale(self, current: Mapping[str, str]) -> list[str]:
        """Remove the rows labelled with a current input's label but of another content.

        Parameters
        ----------
        current
            Label -> content hash of this run's inputs.

        Returns
        -------
        list of str
            One message per changed input (how many rows of its old content went). A row
            whose content is still an input under another label is relabelled instead.
        """
        by_hash = {}
        for label, h in current.items():
            by_hash.setdefault(h, label)
        gone: dict[str, tuple[str, int]] = {}
        for key, row in list(self._rows.items()):
            label = row["instance"]
            if label in current and key[0] != current[label]:
                if key[0] in by_hash:
                    row["instance"] = by_hash[key[0]]
                else:
                    del self._rows[key]
                    old, n = gone.get(label, (key[0], 0))
                    gone[label] = (old, n + 1)
                self._dirty = True
        if self._dirty:
            self.compact()
        return [
            f"{label}: its content changed since it was stored (content hash {old[:12]}, now "
            f"{current[label][:12]}): its {n} stored row(s) were removed and are recomputed"
            for label, (old, n) in gone.items()
        ]

    def frame(self, order: Sequence[Key] | None = None) -> pd.DataFrame:
        """All stored rows as a schema frame; ``order`` lists keys to put first, in order."""
        rows = self._rows
        keys: list[Key] = []
        if order is not None:
            seen: set[Key] = set()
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
    @property
    def fileno(self) -> int | None:
        """File descriptor of the locked journal (a forked worker closes it)."""
        return None if self._fh is None else self._fh.fileno()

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

    def compact(self, order: Sequence[Key] | None = None) -> None:
        """Rewrite the results file atomically with every row, then empty the journal."""
        if self._fh is None:
            return
        atomic_write(self.path, _encode(self.frame(order), self.suffix))
        self._fh.truncate(0)
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._dirty = False
        self._last_compact = time.monotonic()

    def close(self, *, compact: bool = True, order: Sequence[Key] | None = None):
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
