"""Which CSV column is which contract channel, in which unit.

The contract's header (``time_s,drum_accel_mps2,...``) reads as it is; any
other export through its sniffed dialect (:mod:`pipeline.io.csv.dialect`)
and the input mapping's ``column`` names, matched as written or without
their unit (``Bandage [g]`` matches ``Bandage``). A unit in brackets is
converted (``[g]`` -> m/s^2, ``[ms]`` -> s, ``[Hz]`` -> rpm, ``[kg cm]`` -> kg m); a mapping's
``scale`` wins over it. A file that cannot be laid out is refused naming its
header, the delimiter guessed and the closest match.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ...errors import InputError
from ...recording import ACCEL_CHANNELS, AMPLITUDE_COLUMN, CSV_COLUMNS
from ..gnss import GNSS_COLUMNS
from ..input_map import (
    AMPLITUDE_NAME,
    PASS_NAME,
    PHASE_NAME,
    RPM_NAME,
    TIME_UNITS,
    InputMap,
    unit_factor,
    units_of,
)
from ..refusals import csv_refusal
from .dialect import DELIMITERS, Sniffed, first_line_fields, is_iso_time, sniff, split_unit

TIME_COLUMN = "time_s"
RPM_COLUMN = "vibrator_rpm"
PASS_COLUMN = "pass"
PHASE_COLUMN = "phase_pulse"
#: The units in the contract's column names (accelerations, the eccentric moment).
UNIT_SUFFIXES = ("_mps2", "_kgm")
#: Contract column of each channel, by channel name.
CONTRACT_COLUMN = {**CSV_COLUMNS, RPM_NAME: RPM_COLUMN, PASS_NAME: PASS_COLUMN,
                   PHASE_NAME: PHASE_COLUMN, AMPLITUDE_NAME: AMPLITUDE_COLUMN}
#: Channels an export may leave out without a warning.
OPTIONAL_CHANNELS = (PASS_NAME, PHASE_NAME, AMPLITUDE_NAME)


@dataclass(frozen=True)
class Layout:
    """A CSV file's layout: dialect, and per contract column its header text and scale.

    ``columns`` maps contract column names (``time_s``, ``drum_accel_mps2``, ...)
    to the header text; ``scale`` to ``(factor, offset)``, the contract value
    being ``raw * factor - offset``; ``iso_time`` is True when the time column
    holds ISO 8601 times (absolute) instead of seconds.
    """

    sniffed: Sniffed
    columns: dict[str, str]
    scale: dict[str, tuple[float, float]] = field(default_factory=dict)
    iso_time: bool = False
    notes: list[str] = field(default_factory=list)


NAME = "csv"
SUFFIXES = (".csv",)


def detect(path: str | Path) -> bool:
    """True when the first line is a contract CSV header (``time_s`` and a channel),
    or, for a ``.csv`` file, when a header row followed by rows of numbers is
    found in some dialect (the reader then says what it cannot map)."""
    p = Path(path)
    if contract_header(p) is not None:
        return True
    return p.suffix.lower() in SUFFIXES and sniff(p) is not None


def contract_header(path: Path) -> list[str] | None:
    """The first line split at commas when it is the contract's header, else None."""
    cols = first_line_fields(path, ",")
    if not cols or TIME_COLUMN not in cols:
        return None
    return cols if any(c in cols for c in (*CSV_COLUMNS.values(), RPM_COLUMN)) else None


def _find(header: list[str], want: str) -> str | None:
    """The header field for ``want``: as written, or with the unit in brackets
    instead of in the name (``drum_accel [g]`` for ``drum_accel_mps2``,
    ``m0r [kg m]`` for ``m0r_kgm``)."""
    if want in header:
        return want
    bases = {split_unit(want)[0]}
    bases |= {want[:-len(s)] for s in UNIT_SUFFIXES if want.endswith(s)}
    for h in header:
        if split_unit(h)[0] in bases:
            return h
    return None


def _refuse(source: str, what: str, sn: Sniffed, wanted: dict[str, str], given: bool) -> None:
    raise InputError(source, csv_refusal(what, sn.header, sn.delimiter, not given, wanted))


def _unit(source: str, column: str, channel: str, input_map: InputMap | None
          ) -> tuple[float, float, str]:
    """``(factor, offset, how)`` for one column: the mapping's scale, else its unit."""
    m = input_map.channels.get(channel) if input_map is not None else None
    if m is not None and not m.column:
        m = None  # a mapping of MCAP topics says nothing about CSV columns
    offset = m.offset if m is not None else 0.0
    how = f", offset {m.offset_text}" if m is not None and m.offset_text else ""
    if m is not None and m.scale_text:
        return m.factor, offset, f"scale {m.scale_text} (mapping){how}"
    unit = split_unit(column)[1]
    if not unit:
        return 1.0, offset, "contract unit" + how
    factor = unit_factor(unit, channel)
    if factor is None:
        known = units_of(channel)
        raise InputError(source, f"column {column!r}: unit {unit!r} unknown for {channel} "
                         f"(known: {', '.join(k for k in known if k)}); set scale in "
                         f"[input.{channel}]", channel)
    return factor, offset, f"unit {unit} from the header (x{factor:g}){how}"


def _sniffed(path: Path, source: str, input_map: InputMap | None) -> Sniffed:
    dialect = input_map.csv if input_map is not None else None
    plain = dialect is None or (dialect.delimiter in (None, ",") and dialect.decimal in
                                (None, ".") and dialect.header_row in (None, 1))
    cols = contract_header(path) if plain else None
    if cols is not None:
        return Sniffed(",", ".", 0, cols)
    sn = sniff(path, dialect)
    if sn is None:
        first = first_line_fields(path, ",")
        raise InputError(source, "no header row followed by rows of numbers found (first "
                         f"line: {','.join(first or [])!r}; tried delimiters "
                         + " ".join(repr(d) for d in DELIMITERS) + ")")
    return sn


def resolve_layout(path: Path, source: str, input_map: InputMap | None) -> Layout:
    """The layout of a CSV file, or a refusal naming what was found.

    Raises
    ------
    InputError
        No header row, no time column, no accelerometer column, a column the
        mapping names that is not there, or a unit that is not known.
    """
    sn = _sniffed(path, source, input_map)
    dialect = input_map.csv if input_map is not None else None
    given = dialect is not None and dialect.delimiter is not None
    want_time = (dialect.time_column if dialect is not None and dialect.time_column
                 else TIME_COLUMN)
    time_col = _find(sn.header, want_time)
    found_by_unit = time_col is None and want_time == TIME_COLUMN
    if found_by_unit:
        time_col = _time_by_unit(sn.header)
    if time_col is None:
        _refuse(source, f"no {want_time!r} column", sn, {"time": want_time}, given)
    columns = {TIME_COLUMN: time_col}
    wanted = {}
    for name, contract in CONTRACT_COLUMN.items():
        mapped = input_map.column_of(name) if input_map is not None else None
        hit = _find(sn.header, mapped or contract)
        if mapped and hit is None:
            _refuse(source, f"no column {mapped!r} for {name}, as the mapping says", sn,
                    {name: mapped}, given)
        if hit is not None:
            columns[contract] = hit
        elif name not in OPTIONAL_CHANNELS:
            wanted[name] = contract
    for name in GNSS_COLUMNS:  # optional (v2), read as written
        if name in sn.header:
            columns[name] = name
    if not any(CSV_COLUMNS[n] in columns for n in ACCEL_CHANNELS):
        _refuse(source, "no accelerometer column (expected one of "
                + ", ".join(CSV_COLUMNS.values()) + ")", sn, wanted, given)
    layout = _with_units(source, sn, columns, input_map)
    if found_by_unit:
        layout.notes.append(f"time column {time_col!r} sniffed: no {TIME_COLUMN!r} column, "
                            "its unit a time")
    return layout


def _time_by_unit(header: list[str]) -> str | None:
    """The time column of a DAQ export that names it in its own language: a
    ``time [s]`` anywhere, else the first column when its unit is a time
    (``Zeit [s]``, ``Temps [ms]``); a later column in seconds may be a duration."""
    hit = next((h for h in header if split_unit(h) == ("time", "s")), None)
    if hit is None and header and split_unit(header[0])[1] in TIME_UNITS:
        hit = header[0]
    return hit


def _with_units(source: str, sn: Sniffed, columns: dict[str, str],
                input_map: InputMap | None) -> Layout:
    by_contract = {v: k for k, v in CONTRACT_COLUMN.items()}
    scale, notes = {}, list(sn.assumed)
    time_col = columns[TIME_COLUMN]
    t_idx = sn.header.index(time_col)
    fmt = input_map.csv.time_format if input_map is not None else None
    iso = fmt == "iso" or (fmt is None and len(sn.first_row) > t_idx
                           and is_iso_time(sn.first_row[t_idx]))
    if iso:
        notes.append(f"time column {time_col!r}: ISO 8601 times (absolute)"
                     + ("" if fmt else " (sniffed)"))
    else:
        factor, _, how = _unit(source, time_col, "time", None)
        scale[TIME_COLUMN] = (factor, 0.0)
        if time_col != TIME_COLUMN:
            notes.append(f"time column {time_col!r}: seconds ({how})")
    for contract, col in columns.items():
        if contract == TIME_COLUMN:
            continue
        channel = by_contract.get(contract, contract)
        factor, offset, how = _unit(source, col, channel, input_map)
        scale[contract] = (factor, offset)
        if col != contract or how != "contract unit":
            notes.append(f"{channel} <- column {col!r} ({how})")
    return Layout(sn, columns, scale, iso, notes)
