"""Our JSON format: the plain structure of :meth:`Instance.to_dict`."""

from __future__ import annotations

import json

from ..errors import FormatError
from ..instance import Instance
from . import Format, register_format

__all__ = ["loads", "dumps"]


def loads(text: str, source: str = "<string>") -> Instance:
    """Parse JSON text into an instance."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise FormatError(f"invalid JSON: {exc.msg} (column {exc.colno})", path=source,
                          line=exc.lineno) from None
    return Instance.from_dict(data)


def dumps(instance: Instance) -> str:
    """Serialise an instance (floats are written with ``repr``, so they round-trip exactly)."""
    return json.dumps(instance.to_dict(), indent=1) + "\n"


register_format(Format("json", (".json",), loads, dumps))
