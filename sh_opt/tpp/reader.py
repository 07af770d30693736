"""Reader for TPPLIB ``.tpp`` files (Laporte, Riera-Ledesma and Salazar-Gonzalez).

The layout is TSPLIB's with two more sections::

    NAME : ...                      header lines ``KEY : value`` (value may be empty)
    DIMENSION : 50                  depot + markets
    EDGE_WEIGHT_TYPE : EUC_2D
    NODE_COORD_SECTION :            DIMENSION lines ``id x y``
    DEMAND_SECTION :                a count line K, then K lines ``product demand``
    OFFER_SECTION :                 DIMENSION lines ``market n (product price quantity) x n``
    EOF

Node 1 is the depot; its offer line is ``1 0``. Reading is two steps: :func:`parse` turns the
text into a plain dict (checking every line), :func:`build` makes the :class:`TPPInstance`.
Every error names the file, the line and the offending value.

Nothing is read silently wrong:

- the file must end with its ``EOF`` line (every TPPLIB file does), so a file cut anywhere,
  even inside its last number, is refused; a non-blank line after ``EOF`` is refused too;
- ``DIMENSION`` is checked before anything is allocated: at most
  :data:`sh_opt.instance.MAX_NODES`; the product count must not exceed the lines that
  follow it, and nodes x products at most :data:`MAX_CELLS`;
- every integer (quantity, demand) is at most :data:`~sh_opt.tpp.model.MAX_INT` = 2^53 (what
  the solver's doubles hold exactly), and each product's total supply too (no wrap-around);
- the file is read bounded (see :mod:`sh_opt._io`); its SHA-256 is kept in the metadata.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from .._build import MAX_NODES
from .._io import read_text, sha256_text
from ..errors import FormatError, InstanceError
from .model import DISTANCE_RULES, MAX_INT, TPPInstance

__all__ = ["read_tpp", "loads", "parse", "build"]

_SECTIONS = ("NODE_COORD_SECTION", "DEMAND_SECTION", "OFFER_SECTION")
_KNOWN_KEYS = ("NAME", "TYPE", "COMMENT", "DIMENSION", "EDGE_WEIGHT_TYPE", "DISPLAY_DATA_TYPE")
#: Most (node, product) cells of the price and quantity tables (80 MB each as float64).
MAX_CELLS = 10**7


class _Lines:
    """The non-blank lines of a file as ``(line number, tokens)``, with located errors."""

    def __init__(self, text: str, source: str) -> None:
        self.source = source
        self.rows = [
            (no, line.split()) for no, line in enumerate(text.splitlines(), 1) if line.strip()
        ]
        self.pos = 0

    def remaining(self) -> int:
        """How many non-blank lines are left."""
        return len(self.rows) - self.pos

    def peek(self) -> tuple[int, list[str]] | None:
        return self.rows[self.pos] if self.pos < len(self.rows) else None

    def next(self, what: str) -> tuple[int, list[str]]:
        row = self.peek()
        if row is None:
            last = self.rows[-1][0] if self.rows else None
            raise FormatError(f"file ends early: expected {what}", path=self.source, line=last)
        self.pos += 1
        return row

    def item(self, what: str, short: str) -> tuple[int, list[str]]:
        """The next line of a section, which must not be a section name or EOF (``short``)."""
        no, toks = self.next(what)
        if _section_name(toks) or toks == ["EOF"]:
            raise self.error(no, short)
        return no, toks

    def error(self, line: int, message: str) -> FormatError:
        return FormatError(message, path=self.source, line=line)


def _section_name(tokens: list[str]) -> str | None:
    head = tokens[0].rstrip(":")
    if head in _SECTIONS and (len(tokens) == 1 or tokens[1:] == [":"] or tokens[0].endswith(":")):
        return head
    return None


def _int(lines: _Lines, line: int, tok: str, what: str, lo: int | None = None,
         hi: int = MAX_INT, why: str = "2^53, the largest integer the solver represents "
         "exactly") -> int:
    if len(tok) > 40:  # int() of a huge digit string is slow and the value is refused anyway
        shown = f"{tok[:12]}... ({len(tok)} characters)"
        if tok.lstrip("+-").isdigit():
            raise lines.error(line, f"{what} must be at most {hi} ({why}), got {shown}")
        raise lines.error(line, f"{what} must be an integer, got {shown}")
    try:
        v = int(tok)
    except ValueError:
        raise lines.error(line, f"{what} must be an integer, got {tok!r}") from None
    if lo is not None and v < lo:
        raise lines.error(line, f"{what} must be >= {lo}, got {v}")
    if v > hi:
        raise lines.error(line, f"{what} must be at most {hi} ({why}), got {tok}")
    return v


def _num(lines: _Lines, line: int, tok: str, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise lines.error(line, f"{what} must be a number, got {tok!r}") from None
    if not math.isfinite(v):
        raise lines.error(line, f"{what} must be finite, got {tok!r}")
    return v


def _header(lines: _Lines) -> tuple[dict[str, str], dict[str, int]]:
    """The header as ``{KEY: value}`` and the line number of each key."""
    header: dict[str, str] = {}
    where: dict[str, int] = {}
    while (row := lines.peek()) is not None and _section_name(row[1]) is None:
        no, toks = lines.next("a header line")
        text = " ".join(toks)
        if text == "EOF":
            raise lines.error(no, "EOF before any section")
        key, sep, value = text.partition(":")
        key = key.strip().upper()
        if not sep or not key or " " in key:
            raise lines.error(
                no, f"expected a header line 'KEY : value' or a section, got {text!r}"
            )
        if key in header:
            raise lines.error(no, f"header key {key} given twice")
        header[key] = value.strip()
        where[key] = no
    return header, where


def _coords(lines: _Lines, n: int) -> list[list[float]]:
    xy: list[list[float] | None] = [None] * n
    for _ in range(n):
        no, toks = lines.item(f"{n} lines 'id x y' in NODE_COORD_SECTION",
                              f"NODE_COORD_SECTION has fewer than DIMENSION = {n} lines")
        if len(toks) != 3:
            raise lines.error(
                no, f"expected 'id x y' (3 values), got {len(toks)}: {' '.join(toks)!r}"
            )
        i = _int(lines, no, toks[0], "node id", 1)
        if i > n:
            raise lines.error(no, f"node id {i} exceeds DIMENSION = {n}")
        if xy[i - 1] is not None:
            raise lines.error(no, f"node {i} is given twice")
        xy[i - 1] = [
            _num(lines, no, toks[1], f"node {i} x"),
            _num(lines, no, toks[2], f"node {i} y"),
        ]
    return xy  # type: ignore[return-value]


def _demands(lines: _Lines, n: int) -> list[int]:
    no, toks = lines.next("the product count of DEMAND_SECTION")
    if len(toks) != 1:
        raise lines.error(no, f"expected the number of products, got {' '.join(toks)!r}")
    k = _int(lines, no, toks[0], "number of products", 1)
    if k > lines.remaining():
        raise lines.error(no, f"file ends early: expected {k} lines 'product demand' in "
                              f"DEMAND_SECTION, but only {lines.remaining()} lines follow")
    if k * n > MAX_CELLS:
        raise lines.error(no, f"{k} products x {n} nodes is more than the {MAX_CELLS} "
                              "(node, product) cells a TPP instance may have")
    demand: list[int | None] = [None] * k
    for _ in range(k):
        no, toks = lines.item(f"{k} lines 'product demand' in DEMAND_SECTION",
                              f"DEMAND_SECTION has fewer than the announced {k} lines")
        if len(toks) != 2:
            raise lines.error(no, f"expected 'product demand' (2 values), got {' '.join(toks)!r}")
        p = _int(lines, no, toks[0], "product id", 1)
        if p > k:
            raise lines.error(no, f"product id {p} exceeds the product count {k}")
        if demand[p - 1] is not None:
            raise lines.error(no, f"product {p} is given twice")
        demand[p - 1] = _int(lines, no, toks[1], f"demand of product {p}", 0)
    return demand  # type: ignore[return-value]


def _offers(lines: _Lines, n: int, k: int) -> list[list[list[float]]]:
    offers: list[list[list[float]] | None] = [None] * n
    for _ in range(n):
        no, toks = lines.item(f"{n} lines in OFFER_SECTION",
                              f"OFFER_SECTION has fewer than DIMENSION = {n} lines")
        if len(toks) < 2:
            raise lines.error(no, f"expected 'market count offers...', got {' '.join(toks)!r}")
        i = _int(lines, no, toks[0], "market id", 1)
        if i > n:
            raise lines.error(no, f"market id {i} exceeds DIMENSION = {n}")
        if offers[i - 1] is not None:
            raise lines.error(no, f"market {i} is given twice")
        m = _int(lines, no, toks[1], f"offer count of market {i}", 0)
        if len(toks) != 2 + 3 * m:
            raise lines.error(
                no, f"market {i} announces {m} offers, so {2 + 3 * m} values are expected, "
                f"got {len(toks)}"
            )
        if i == 1 and m != 0:
            raise lines.error(
                no, f"node 1 is the depot and must offer nothing ('1 0'), got {m} offers"
            )
        row: list[list[float]] = []
        seen: set[int] = set()
        for j in range(m):
            p_tok, price_tok, q_tok = toks[2 + 3 * j : 5 + 3 * j]
            p = _int(lines, no, p_tok, f"market {i} product id", 1)
            if p > k:
                raise lines.error(no, f"market {i}: product id {p} exceeds the product count {k}")
            if p in seen:
                raise lines.error(no, f"market {i} offers product {p} twice")
            seen.add(p)
            price = _num(lines, no, price_tok, f"market {i} price of product {p}")
            if price < 0:
                raise lines.error(no, f"market {i}: price of product {p} is negative: {price_tok}")
            q = _int(lines, no, q_tok, f"market {i} quantity of product {p}", 1)
            row.append([p, price, q])
        offers[i - 1] = row
    return offers  # type: ignore[return-value]


def parse(text: str, source: str = "<string>") -> dict[str, Any]:
    """Parse TPPLIB text into a plain dict (``header``, ``coords``, ``demand``, ``offers``).

    Raises
    ------
    FormatError
        With the file, the line and the offending value.
    """
    lines = _Lines(text, source)
    header, where = _header(lines)
    if "DIMENSION" not in header:
        raise FormatError("the header has no DIMENSION", path=source)
    n = _int(lines, where["DIMENSION"], header["DIMENSION"], "DIMENSION", 2, MAX_NODES,
             "the most nodes an instance may have, sh_opt.instance.MAX_NODES")
    if header.get("TYPE", "TPP") not in ("TPP", ""):
        raise lines.error(where["TYPE"], f"TYPE is {header['TYPE']!r}, expected 'TPP'")
    ewt = header.get("EDGE_WEIGHT_TYPE", "EUC_2D")
    if ewt not in ("EUC_2D", ""):
        raise lines.error(
            where["EDGE_WEIGHT_TYPE"], f"EDGE_WEIGHT_TYPE {ewt!r} is not supported; expected EUC_2D"
        )
    data: dict[str, Any] = {"header": header}
    eof = False
    while lines.peek() is not None:
        no, toks = lines.next("a section")
        if toks == ["EOF"]:
            eof = True
            if (extra := lines.peek()) is not None:
                raise lines.error(extra[0], f"text after EOF: {' '.join(extra[1])[:60]!r}")
            break
        name = _section_name(toks)
        if name is None:
            raise lines.error(no, f"expected a section or EOF, got {' '.join(toks)!r}")
        if name in data:
            raise lines.error(no, f"{name} appears twice")
        if name == "NODE_COORD_SECTION":
            data[name] = _coords(lines, n)
        elif name == "DEMAND_SECTION":
            data[name] = _demands(lines, n)
        else:
            if "DEMAND_SECTION" not in data:
                raise lines.error(no, "OFFER_SECTION must come after DEMAND_SECTION")
            data[name] = _offers(lines, n, len(data["DEMAND_SECTION"]))
    for name in _SECTIONS:
        if name not in data:
            raise FormatError(f"the file has no {name}", path=source)
    if not eof:
        last = lines.rows[-1][0] if lines.rows else None
        raise FormatError("the file ends without its EOF line: it may be cut short (a cut "
                          "inside the last number would go unseen), so it is refused",
                          path=source, line=last)
    return {
        "name": header.get("NAME", ""),
        "header": header,
        "coords": data["NODE_COORD_SECTION"],
        "demand": data["DEMAND_SECTION"],
        "offers": data["OFFER_SECTION"],
    }


def build(
    data: dict[str, Any], *, distance: str = "floor", source: str | None = None
) -> TPPInstance:
    """Build a :class:`TPPInstance` from the output of :func:`parse`."""
    if distance not in DISTANCE_RULES:
        raise InstanceError(
            f"unknown distance rule {distance!r}; expected one of {', '.join(DISTANCE_RULES)}",
            field="distance",
        )
    coords = np.array(data["coords"], dtype=float)
    n, k = len(coords), len(data["demand"])
    price = np.full((n, k), np.inf)
    quantity = np.zeros((n, k), dtype=np.int64)
    for i, row in enumerate(data["offers"]):
        for p, pr, q in row:
            price[i, int(p) - 1] = pr
            quantity[i, int(p) - 1] = q
    name = data.get("name") or (Path(source).name.removesuffix(".tpp") if source else "")
    meta = {"source": source, "header": dict(data["header"])}
    if data.get("sha256"):
        meta["sha256"] = data["sha256"]
    try:
        return TPPInstance(
            name, coords, 0, price, quantity, np.array(data["demand"], dtype=np.int64),
            distance, meta,
        )
    except InstanceError as exc:
        raise exc.located(path=source) from None


def loads(text: str, source: str = "<string>", *, distance: str = "floor") -> TPPInstance:
    """Parse and build a TPPLIB text (its SHA-256 goes into ``metadata["sha256"]``)."""
    data = parse(text, source)
    data["sha256"] = sha256_text(text)
    return build(data, distance=distance, source=source)


def read_tpp(
    path: str | os.PathLike[str], *, distance: str = "floor", max_bytes: int | None = None
) -> TPPInstance:
    """Read a ``.tpp`` file as a :class:`TPPInstance` (the TPP itself; :func:`sh_opt.read`
    gives its default conversion into a hunt).

    Strict UTF-8, truncated Euclidean distances by default, read bounded (``max_bytes``,
    default 256 MiB or ``$SH_OPT_MAX_READ_MB``).
    """
    source = str(path)
    return loads(read_text(path, max_bytes=max_bytes), source, distance=distance)
