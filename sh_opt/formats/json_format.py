"""Our JSON format: the plain structure of :meth:`Instance.to_dict`.

Reading checks the text against the JSON Schema shipped in the package
(``sh_opt/schemas/instance.schema.json``, draft 2020-12) first, so a structural mistake is
reported with its JSON path and value; then :meth:`Instance.from_dict` checks what needs the
whole instance (names exist, probabilities sum to 1, nodes are reachable).
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any

from ..errors import FormatError, InstanceError
from ..instance import Instance

__all__ = ["loads", "dumps", "schema", "validate"]

_SHOWN = 60  # characters of an offending value shown in a message
_LINE = 96  # a JSON value this short is written on one line


@cache
def schema() -> dict[str, Any]:
    """The JSON Schema of the instance format, as shipped in the package."""
    text = resources.files("sh_opt").joinpath("schemas/instance.schema.json").read_text("utf-8")
    return json.loads(text)


@cache
def _validator() -> Any:
    from jsonschema import Draft202012Validator

    return Draft202012Validator(schema())


def _json_path(parts: Any) -> str:
    out = "$"
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else f".{p}"
    return out


def validate(data: Any, source: str = "<string>") -> None:
    """Check a parsed JSON document against the schema.

    Raises
    ------
    FormatError
        Naming the JSON path of the first (most relevant) violation and the value found there.
    """
    from jsonschema.exceptions import best_match

    error = best_match(_validator().iter_errors(data))
    if error is None:
        return
    message = f"schema violation: {error.message}"
    if not isinstance(error.instance, (dict, list)):  # containers are named by the path
        value = json.dumps(error.instance)
        message += f" (value {value if len(value) <= _SHOWN else value[:_SHOWN - 3] + '...'})"
    raise FormatError(message, field=_json_path(error.absolute_path), path=source)


class _DuplicateKey(Exception):
    def __init__(self, key: str) -> None:
        super().__init__(key)
        self.key = key


class _Constant(Exception):
    pass


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook``: a dict, refusing a key given twice (json keeps the last)."""
    out = dict(pairs)
    if len(out) != len(pairs):
        seen: set[str] = set()
        for k, _ in pairs:
            if k in seen:
                raise _DuplicateKey(k)
            seen.add(k)
    return out


def _constant(name: str) -> Any:
    """``parse_constant``: Python's json reads NaN and Infinity, which JSON does not have."""
    raise _Constant(name)


def _line_of_constant(text: str, name: str) -> int | None:
    """Line of the first ``name`` (NaN, Infinity, -Infinity) outside a string."""
    import re

    for m in re.finditer(re.escape(name), text):
        before = re.sub(r'\\.', "", text[: m.start()])  # drop escaped characters
        if before.count('"') % 2 == 0:
            return text.count("\n", 0, m.start()) + 1
    return None  # pragma: no cover  (json found it outside a string)


def _locate_duplicate(text: str, key: str) -> tuple[int | None, int | None]:
    """Line and column of the second occurrence of ``key`` in one object (error path only:
    a pure-Python pass that tracks where each key starts)."""
    from json import decoder, scanner

    found: list[int] = []

    def parse_object(s_and_end: tuple[str, int], strict: bool, scan_once: Any, *rest: Any
                     ) -> tuple[dict[str, Any], int]:
        s, end = s_and_end
        seen: set[str] = set()
        pos = end
        result: dict[str, Any] = {}
        while True:
            pos = decoder.WHITESPACE.match(s, pos).end()
            if s[pos:pos + 1] == "}":
                return result, pos + 1
            if s[pos:pos + 1] == ",":
                pos = decoder.WHITESPACE.match(s, pos + 1).end()
            at = pos
            k, pos = decoder.scanstring(s, pos + 1, strict)
            if k in seen and k == key and not found:
                found.append(at)
            seen.add(k)
            pos = decoder.WHITESPACE.match(s, pos).end() + 1  # the colon
            pos = decoder.WHITESPACE.match(s, pos).end()
            result[k], pos = scan_once(s, pos)

    dec = json.JSONDecoder()
    dec.parse_object = parse_object  # type: ignore[assignment]
    dec.scan_once = scanner.py_make_scanner(dec)
    try:
        dec.decode(text)
    except (ValueError, RecursionError):  # pragma: no cover  (the text parsed once already)
        pass
    if not found:
        return None, None
    at = found[0]
    return text.count("\n", 0, at) + 1, at - (text.rfind("\n", 0, at) + 1) + 1


def loads(text: str, source: str = "<string>") -> Instance:
    """Parse JSON text into an instance (schema first, then the builder).

    Raises
    ------
    FormatError
        Invalid JSON (with line and column; or nested too deeply to parse; a key repeated in
        one object, with the key and its line; ``NaN`` or ``Infinity``, which are not JSON)
        or a schema violation (with the JSON path).
    InstanceError
        Invalid values, naming the field.
    """
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys, parse_constant=_constant)
    except json.JSONDecodeError as exc:
        raise FormatError(f"invalid JSON: {exc.msg} (column {exc.colno})", path=source,
                          line=exc.lineno) from None
    except RecursionError:
        raise FormatError("invalid JSON: nested too deeply", path=source) from None
    except _DuplicateKey as exc:
        line, col = _locate_duplicate(text, exc.key)
        raise FormatError(f"invalid JSON: key {exc.key!r} appears twice in one object (the "
                          "second at column "
                          f"{col}); a repeated key would silently override the first",
                          path=source, line=line) from None
    except _Constant as exc:
        raise FormatError(f"invalid JSON: {exc.args[0]} is not a JSON number", path=source,
                          line=_line_of_constant(text, exc.args[0])) from None
    validate(data, source)
    try:
        return Instance.from_dict(data)
    except InstanceError as exc:
        raise exc.located(path=source) from None


def dumps(instance: Instance) -> str:
    """Serialise an instance (floats are written with ``repr``, so they round-trip exactly).

    The layout is for people: one node, edge, matrix row or placement per line.
    """
    return _layout(instance.to_dict(), 0) + "\n"


def _short(value: Any, budget: int) -> str | None:
    """``json.dumps(value)`` if it has at most ``budget`` characters, else ``None`` (found
    without serialising more than ``budget`` characters)."""
    if isinstance(value, (list, dict)):
        parts, total = [], 2
        pairs = value.items() if isinstance(value, dict) else ((None, v) for v in value)
        for k, v in pairs:
            head = "" if k is None else json.dumps(k) + ": "
            part = _short(v, budget - total - len(head))
            if part is None:
                return None
            parts.append(head + part)
            total += len(head) + len(part) + 2
            if total - 2 > budget:
                return None
        inner = ", ".join(parts)
        text = ("{" + inner + "}") if isinstance(value, dict) else ("[" + inner + "]")
    else:
        text = json.dumps(value)
    return text if len(text) <= budget else None


def _layout(value: Any, depth: int, used: int = 0) -> str:
    """JSON text where a value that fits the line (or a list of scalars) stays on one line;
    ``used`` is the width already taken on the line by the indent and the key."""
    if not isinstance(value, (list, dict)):
        return json.dumps(value)
    if depth > 0:
        if isinstance(value, list) and not any(isinstance(v, (list, dict)) for v in value):
            return json.dumps(value)  # a row: one line, however long
        flat = _short(value, _LINE - used - 1)
        if flat is not None:
            return flat
    pad = " " * (depth + 1)
    if isinstance(value, dict):
        items = []
        for k, v in value.items():
            head = f"{pad}{json.dumps(k)}: "
            items.append(head + _layout(v, depth + 1, len(head)))
        return "{\n" + ",\n".join(items) + "\n" + " " * depth + "}" if items else "{}"
    if isinstance(value, list):
        items = [pad + _layout(v, depth + 1, len(pad)) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + " " * depth + "]" if items else "[]"
    raise TypeError(f"not JSON: {type(value).__name__}")  # pragma: no cover

