"""Domain exceptions of sh_opt.

Every error names what is wrong, where (file, line or field, object, node) and the value, so
that a user can fix the input without reading the code.
"""

from __future__ import annotations

__all__ = ["ShOptError", "InstanceError", "ObservationError", "PolicyError", "FormatError"]


class ShOptError(Exception):
    """Base class of every error raised on purpose by sh_opt."""


class InstanceError(ShOptError, ValueError):
    """An instance (or an instance file) is invalid.

    Parameters
    ----------
    message
        What is wrong, with the offending value.
    field
        Where in the instance, e.g. ``"objects[2] 'mug'"`` or ``"costs.matrix[1][3]"``.
    path
        The file it came from, if any.
    line
        The 1-based line number in ``path``, if known.
    """

    def __init__(
        self,
        message: str,
        *,
        field: str | None = None,
        path: str | None = None,
        line: int | None = None,
    ) -> None:
        self.message = message
        self.field = field
        self.path = path
        self.line = line
        super().__init__(str(self))

    def __str__(self) -> str:
        where = ""
        if self.path is not None:
            where = str(self.path)
            if self.line is not None:
                where += f":{self.line}"
            where += ": "
        if self.field:
            where += f"{self.field}: "
        return where + self.message

    def located(self, *, path: str | None = None, line: int | None = None) -> InstanceError:
        """Return a copy of this error (same class) that also names the file and line."""
        return type(self)(
            self.message,
            field=self.field,
            path=path if path is not None else self.path,
            line=line if line is not None else self.line,
        )


class FormatError(InstanceError):
    """A file cannot be parsed (malformed line, unknown section, bad encoding, unknown format)."""


class ObservationError(ShOptError, ValueError):
    """An observation contradicts the belief state (or names an unknown node or object)."""


class PolicyError(ShOptError, RuntimeError):
    """A policy cannot be used on an instance, or chose an invalid node."""
