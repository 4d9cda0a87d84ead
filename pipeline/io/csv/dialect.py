"""CSV dialects of DAQ exports, sniffed: delimiter, decimal comma, header row, units.

An export may open with a preamble (instrument, date), separate fields with
``;`` or a tab, write decimal commas and put units in brackets in the header
(``Bandage [g]``, ``Zeit [s]``). What the mapping does not say is guessed
from the first lines of the file; each guess is returned in words for the
recording's processing record.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..input_map import ACCEL_UNITS, MOMENT_UNITS, RPM_UNITS, TIME_UNITS, CsvDialect

#: Delimiters tried, in order of preference on a tie.
DELIMITERS = (",", ";", "\t", "|")
#: Bytes read for sniffing.
SNIFF_BYTES = 1 << 16
#: Data lines after a header that must agree with it on the field count.
AGREE_LINES = 3
_UNIT = re.compile(r"^(.*?)\s*\[([^\]]*)\]\s*$")
_COMMA_NUMBER = re.compile(r"^[-+]?\d+,\d+(?:[eE][-+]?\d+)?$")
_DOT_NUMBER = re.compile(r"^[-+]?\d*\.\d+(?:[eE][-+]?\d+)?$")
KNOWN_UNITS = {*ACCEL_UNITS, *RPM_UNITS, *TIME_UNITS, *MOMENT_UNITS, "-"}
_ISO = re.compile(r"^\d{4}-\d{2}-\d{2}[T ]\d{2}:\d{2}")


@dataclass(frozen=True)
class Sniffed:
    """How a CSV file is laid out.

    Attributes
    ----------
    delimiter, decimal : str
    header_line : int
        0-based line index of the header row (lines before it are skipped).
    header : list of str
        The header fields as written (quotes and spaces stripped); with a
        units row under the names, ``name [unit]``.
    first_row : list of str
        The first data row's fields (for the time format).
    assumed : list of str
        Each guess in words, for the processing record.
    units_line : int or None
        0-based line index of a row of units under the header, skipped.
    """

    delimiter: str
    decimal: str
    header_line: int
    header: list[str]
    first_row: list[str] = field(default_factory=list)
    assumed: list[str] = field(default_factory=list)
    units_line: int | None = None

    def raw_name(self, header_field: str) -> str:
        """The header field as the header row writes it (without a units row's unit)."""
        return split_unit(header_field)[0] if self.units_line is not None else header_field

    def skiprows(self) -> int | list[int]:
        """Lines pandas skips: the preamble, and a units row under the header."""
        if self.units_line is None:
            return self.header_line
        return [*range(self.header_line), self.units_line]


def split_unit(name: str) -> tuple[str, str]:
    """``'Bandage [g]'`` -> ``('Bandage', 'g')``; no brackets -> ``(name, '')``."""
    m = _UNIT.match(name)
    return (m.group(1).strip(), m.group(2).strip()) if m else (name.strip(), "")


def _fields(line: str, delimiter: str) -> list[str]:
    return [c.strip().strip('"').strip() for c in line.split(delimiter)]


def _numberish(text: str) -> bool:
    t = text.strip()
    if t == "" or _COMMA_NUMBER.match(t) or _ISO.match(t):
        return True
    try:
        float(t)
    except ValueError:
        return False
    return True


def _lines(path: Path) -> list[str] | None:
    try:
        with open(path, "rb") as fh:
            head = fh.read(SNIFF_BYTES)
            whole = len(head) < SNIFF_BYTES
    except OSError:
        return None
    if b"\x00" in head:
        return None  # binary, not a text table
    lines = head.decode("utf-8", errors="replace").lstrip("\ufeff").splitlines()
    return lines if whole or len(lines) < 2 else lines[:-1]  # the last may be cut


def _header_at(lines: list[str], delimiter: str) -> int | None:
    """The first line whose field count (>= 2) the next data lines share, and
    which is not itself a row of numbers."""
    counts = [len(line.split(delimiter)) if line.strip() else 0 for line in lines]
    for i, n in enumerate(counts):
        after = [k for k in range(i + 1, len(lines)) if counts[k]][:AGREE_LINES]
        if n < 2 or not after or any(counts[k] != n for k in after):
            continue
        if all(_numberish(c) for c in _fields(lines[i], delimiter)):
            continue  # a data row: this file has no header above it
        if all(all(_numberish(c) for c in _fields(lines[k], delimiter)) for k in after):
            return i
    return None


def _is_unit(text: str) -> bool:
    t = text.strip().strip("[]()").strip()
    return t == "" or t in KNOWN_UNITS or t.lower() in KNOWN_UNITS


def _units_row(lines: list[str], h: int, delimiter: str) -> bool:
    """True when line ``h`` is a row of units under a row of names (DAQ style)."""
    if h == 0:
        return False
    names, units = _fields(lines[h - 1], delimiter), _fields(lines[h], delimiter)
    return (len(names) == len(units) and any(u.strip() for u in units)
            and all(_is_unit(u) for u in units) and not all(_numberish(n) for n in names))


def _decimal(rows: list[list[str]], delimiter: str) -> str:
    cells = [c for r in rows for c in r]
    if delimiter != "," and any(_COMMA_NUMBER.match(c) for c in cells) and not any(
            _DOT_NUMBER.match(c) for c in cells):
        return ","
    return "."


def sniff(path: str | Path, given: CsvDialect | None = None) -> Sniffed | None:
    """The layout of a CSV file; the mapping's ``[input.csv]`` keys win over guesses.

    Returns None when no delimiter gives a header row followed by rows of numbers.
    """
    given = given or CsvDialect()
    lines = _lines(Path(path))
    if not lines:
        return None
    tried = (given.delimiter,) if given.delimiter else DELIMITERS
    for delimiter in tried:
        if given.header_row is not None:
            h = given.header_row - 1
            h = h if 0 <= h < len(lines) else None
        else:
            h = _header_at(lines, delimiter)
        if h is None:
            continue
        units_line = None
        if given.header_row is None and _units_row(lines, h, delimiter):
            units_line, h = h, h - 1
        start = h + 1 if units_line is None else units_line + 1
        rows = [_fields(line, delimiter) for line in lines[start:start + 50] if line.strip()]
        decimal = given.decimal or _decimal(rows, delimiter)
        assumed = []
        if not given.delimiter:
            assumed.append(f"delimiter {delimiter!r} (sniffed)")
        if not given.decimal:
            assumed.append(f"decimal separator {decimal!r} (sniffed)")
        if given.header_row is None:
            assumed.append(f"header row at line {h + 1} (sniffed"
                           + (f"; {h} line(s) before it skipped)" if h else ")"))
        header = _fields(lines[h], delimiter)
        if units_line is not None:
            units = [u.strip("[]()").strip() for u in _fields(lines[units_line], delimiter)]
            header = [f"{n} [{u}]" if u else n for n, u in zip(header, units, strict=True)]
            assumed.append(f"units row at line {units_line + 1} (sniffed)")
        return Sniffed(delimiter, decimal, h, header, rows[0] if rows else [], assumed,
                       units_line)
    return None


def first_line_fields(path: str | Path, delimiter: str) -> list[str] | None:
    """The first line split at ``delimiter`` (for a refusal that found no header)."""
    lines = _lines(Path(path))
    return _fields(lines[0], delimiter) if lines else None


def is_iso_time(text: str) -> bool:
    """True for an ISO 8601 date-time (``2026-12-17T09:30:00.001Z``)."""
    return bool(_ISO.match(text.strip()))
