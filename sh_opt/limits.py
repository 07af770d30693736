"""Limits that name their settings: library keywords in Python, flags on the command line.

A :class:`LimitError` is raised with a message *template* whose fields are settings:

``{max_states}``
    the setting with its value: ``max_states=1000000`` in Python, ``--max-states 1000000``
    on the command line;
``{method=monte-carlo}``
    a suggested value: ``method='monte-carlo'`` / ``--method monte-carlo``;
``{max_states!}``
    the setting's name only: ``max_states`` / ``--max-states``.

``str(error)`` is the Python form; :meth:`LimitError.for_cli` the command-line form, which
``sh-opt`` prints (the one mechanism: the error carries the setting names, the CLI
translates them through :data:`CLI_FLAGS`).

>>> e = LimitError("needs more than {max_states} states; use {method=monte-carlo}",
...                max_states=10)
>>> str(e)
"needs more than max_states=10 states; use method='monte-carlo'"
>>> e.for_cli()
'needs more than --max-states 10 states; use --method monte-carlo'
"""

from __future__ import annotations

import re
from typing import Any

from .errors import ShOptError

__all__ = ["CLI_FLAGS", "LimitError", "check_hunts", "format_bytes", "parse_bytes", "rss_bytes"]

CLI_FLAGS = {"n_hunts": "--hunts"}
"""Library keywords whose flag is not ``--`` + the keyword with ``-`` for ``_``."""

_FIELD = re.compile(r"\{(\w+)(?:(=)([^}]*))?(!)?\}")


def _flag(name: str) -> str:
    return CLI_FLAGS.get(name, "--" + name.replace("_", "-"))


class LimitError(ShOptError):
    """A request beyond a limit; the message names the settings that control it.

    Parameters
    ----------
    template
        The message, with fields ``{name}``, ``{name=value}`` and ``{name!}`` (module
        docstring).
    **values
        The value of each ``{name}`` field.
    """

    def __init__(self, template: str, **values: Any) -> None:
        self.template = template
        self.values = values
        super().__init__(self.render(cli=False))

    def render(self, cli: bool) -> str:
        """The message with Python keywords (``cli=False``) or command-line flags."""

        def field(m: re.Match[str]) -> str:
            name, suggest, value, bare = m.group(1), m.group(2), m.group(3), m.group(4)
            if bare:
                return _flag(name) if cli else name
            if suggest:
                if cli:
                    return f"{_flag(name)} {value}"
                return f"{name}={value if _is_number(value) else repr(value)}"
            v = self.values[name]
            return f"{_flag(name)} {v}" if cli else f"{name}={v!r}"

        return _FIELD.sub(field, self.template)

    def for_cli(self) -> str:
        """The message as the command line shows it (flags instead of keywords)."""
        return self.render(cli=True)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def format_bytes(n: float) -> str:
    """``1536`` -> ``'1.5 KiB'``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024
    raise AssertionError  # pragma: no cover


def parse_bytes(text: str | int) -> int:
    """``'2G'``, ``'500M'``, ``'64K'`` or a plain number of bytes -> bytes (binary units).

    Raises
    ------
    ValueError
        If ``text`` is not a positive size.
    """
    if isinstance(text, int) and not isinstance(text, bool):
        value = text
    else:
        m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)(?:i?b)?\s*", str(text), re.IGNORECASE)
        if not m:
            raise ValueError(f"expected a size such as 2G, 500M or 1048576, got {text!r}")
        scale = 1024 ** "kmgt".index(m.group(2).lower()) * 1024 if m.group(2) else 1
        value = int(float(m.group(1)) * scale)
    if value < 1:
        raise ValueError(f"expected a positive size, got {text!r}")
    return value


def rss_bytes() -> int | None:
    """Resident memory of this process in bytes (Linux ``/proc``; ``None`` elsewhere)."""
    try:
        with open("/proc/self/statm", "rb") as f:
            pages = int(f.read().split()[1])
    except (OSError, ValueError, IndexError):  # pragma: no cover - not Linux
        return None
    import os

    return pages * os.sysconf("SC_PAGE_SIZE")


def check_hunts(n_hunts: int, bytes_per_hunt: int, max_memory: int | None = None) -> None:
    """Refuse, before anything is allocated, a number of hunts whose arrays exceed the budget.

    Raises
    ------
    LimitError
        Naming ``n_hunts`` (``--hunts``) and the memory it would need.
    """
    from .defaults import MAX_MEMORY

    budget = MAX_MEMORY if max_memory is None else max_memory
    need = int(n_hunts) * int(bytes_per_hunt)
    if need > budget:
        raise LimitError(
            "{n_hunts} hunts need about " + format_bytes(need) + " of memory for their "
            f"arrangements and rows, more than the memory budget of {format_bytes(budget)}; "
            "lower {n_hunts!}",
            n_hunts=int(n_hunts),
        )
