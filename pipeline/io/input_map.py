"""Input mapping: other loggers' topics, fields, units and CSV dialects onto the contract.

An ``[input]`` table, in the machine file or in a profile named by
``--input FILE`` (which wins), says per contract channel where its data are::

    [input.drum_accel]
    topic = "/imu/drum"                 # MCAP topic (or column = "..." for a CSV)
    field = "linear_acceleration.z"     # path inside the message
    time = "header.stamp"               # the sample's time: a field, or "log_time"
    scale = "g"                         # "g", a unit ("m/s^2", "rpm", "Hz") or a factor
    offset = "remove gravity"           # subtracted after scaling: "remove gravity" or m/s^2

    [input.frame_front_accel]
    topic = "/imu/front"                # no field: the contract's own message on another topic

    [input.csv]
    delimiter = ";"                     # each CSV key may be left out: it is sniffed
    decimal = ","
    time_column = "Zeit [s]"
    time_format = "seconds"             # or "iso" (ISO 8601 times: absolute)

Channels: ``drum_accel``, ``frame_front_accel``, ``frame_rear_accel``,
``vibrator_rpm``, ``pass``, ``phase_pulse`` (each row or sample above 0.5
after one that is not is a pulse) and ``amplitude`` (contract v3: the
eccentric moment of the amplitude setting in force, kg m, from each message
or each row that gives one). A contract value is ``raw * scale - offset``.
The table is strict: an unknown key names the closest known one.
``docs/input_mapping.md`` documents the ready profiles.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..model.machine import G_MPS2
from .machine_file import KNOWN_TABLES, PAPER_KEYWORD, beside_log_path, read_toml
from .strict import did_you_mean, unknown_keys

ACCEL_NAMES = ("drum_accel", "frame_front_accel", "frame_rear_accel")
RPM_NAME = "vibrator_rpm"
PASS_NAME = "pass"
#: Contract v2's eccentric phase pulse: a topic whose messages (or whose field's
#: rising edges above 0.5) are pulses, or a 0/1 column.
PHASE_NAME = "phase_pulse"
#: Contract v3's amplitude setting in force: its eccentric moment (kg m).
AMPLITUDE_NAME = "amplitude"
#: Channels that are events or settings, not uniformly sampled accelerations.
EVENT_NAMES = (RPM_NAME, PASS_NAME, PHASE_NAME, AMPLITUDE_NAME)
CHANNEL_NAMES = (*ACCEL_NAMES, *EVENT_NAMES)
CHANNEL_KEYS = ("topic", "column", "field", "time", "time_unit", "scale", "offset")
CSV_KEYS = ("delimiter", "decimal", "time_column", "time_format", "header_row")
TABLE_KEYS = (*CHANNEL_NAMES, "csv")
#: The sample's time taken from the MCAP message's log_time (a warning says so).
LOG_TIME = "log_time"
#: Default time field of a per-sample message: a ROS 2 header stamp.
DEFAULT_TIME_FIELD = "header.stamp"
REMOVE_GRAVITY = "remove gravity"
#: Factor to the contract unit (m/s^2 for accelerations, rpm for the speed).
ACCEL_UNITS = {"g": G_MPS2, "m/s^2": 1.0, "m/s²": 1.0, "m/s2": 1.0, "mps2": 1.0,
               "mm/s^2": 1e-3, "mm/s²": 1e-3}
RPM_UNITS = {"rpm": 1.0, "1/min": 1.0, "min^-1": 1.0, "u/min": 1.0, "hz": 60.0,
             "rad/s": 60.0 / (2.0 * math.pi)}
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "µs": 1e-6, "ns": 1e-9}
#: Factor to kg m, the contract unit of an eccentric moment.
MOMENT_UNITS = {"kg m": 1.0, "kgm": 1.0, "kg*m": 1.0, "kg·m": 1.0, "kg.m": 1.0,
                "kg cm": 1e-2, "kgcm": 1e-2, "g cm": 1e-5, "gcm": 1e-5}
TIME_FORMATS = ("seconds", "iso")


def units_of(channel: str) -> dict[str, float]:
    """The units known for ``channel`` (or ``time``), each with its factor to
    the contract unit."""
    return (RPM_UNITS if channel == RPM_NAME else
            TIME_UNITS if channel == "time" else
            MOMENT_UNITS if channel == AMPLITUDE_NAME else
            {"": 1.0, "-": 1.0} if channel in (PASS_NAME, PHASE_NAME) else ACCEL_UNITS)


def unit_factor(unit: str, channel: str) -> float | None:
    """Factor from ``unit`` to the contract unit of ``channel``; None if unknown."""
    text = unit.strip()
    if channel in (RPM_NAME, AMPLITUDE_NAME):
        text = " ".join(text.lower().split())  # "Kg  m" is kg m
    return units_of(channel).get(text)


@dataclass(frozen=True)
class ChannelMap:
    """Where one contract channel's data are, and how they become contract units.

    Attributes
    ----------
    channel : str
        Contract channel name.
    topic, column : str
        MCAP topic or CSV column ("" when not given).
    field : str
        Dotted path of the value inside a message.
    time : str
        Dotted path of the sample's time, or ``log_time``.
    time_unit : str
        Unit of a numeric time field (``ns``, ``us``, ``ms``, ``s``); a ROS
        ``{sec, nanosec}`` stamp needs none.
    factor : float
        Scale to the contract unit.
    offset : float
        Subtracted after scaling, in the contract unit (m/s^2 or rpm).
    scale_text, offset_text : str
        As written, for the processing record ("" when not given).
    """

    channel: str
    topic: str = ""
    column: str = ""
    field: str = ""
    time: str = DEFAULT_TIME_FIELD
    time_unit: str = "ns"
    factor: float = 1.0
    offset: float = 0.0
    scale_text: str = ""
    offset_text: str = ""

    def describe(self) -> str:
        """The mapping in words, for the processing record."""
        src = f"topic {self.topic}" if self.topic else f"column {self.column!r}"
        out = f"{self.channel} <- {src}"
        if self.field:
            out += f" field {self.field}"
        if self.topic and not self.field:
            out += " (the contract's own message, as it is)"
        elif self.topic:
            out += f", time from {self.time}"
        if self.scale_text:
            out += f", scale {self.scale_text} (x{self.factor:g})"
        if self.offset_text:
            out += f", offset {self.offset_text} (-{self.offset:g})"
        return out


@dataclass(frozen=True)
class CsvDialect:
    """CSV reading options; None is sniffed from the file."""

    delimiter: str | None = None
    decimal: str | None = None
    time_column: str | None = None
    time_format: str | None = None
    header_row: int | None = None  # 1-based line number of the header


@dataclass(frozen=True)
class InputMap:
    """A whole ``[input]`` table."""

    channels: dict[str, ChannelMap] = field(default_factory=dict)
    csv: CsvDialect = CsvDialect()
    source: str = ""  # where it came from, in words

    def by_topic(self) -> dict[str, list[ChannelMap]]:
        """Mapped MCAP topics of per-sample messages (a ``field`` given) and the
        channels each feeds."""
        out: dict[str, list[ChannelMap]] = {}
        for m in self.channels.values():
            if m.topic and m.field:
                out.setdefault(m.topic, []).append(m)
        return out

    def renamed(self) -> dict[str, str]:
        """Topics mapped without a ``field``, each with the channel it carries in
        the contract's own message (a log of the contract's schemas on other
        topics)."""
        return {m.topic: m.channel for m in self.channels.values() if m.topic and not m.field}

    def names_csv(self) -> bool:
        """True when the mapping is for CSV exports (columns or an [input.csv] table)."""
        return self.csv != CsvDialect() or any(m.column for m in self.channels.values())

    def column_of(self, channel: str) -> str | None:
        m = self.channels.get(channel)
        return m.column if m is not None and m.column else None


def _text(value: object, key: str, where: str) -> str:
    if not isinstance(value, str):
        raise InputError(where, f"{key} = {value!r}: expected a string")
    return value


def _scale(value: object, channel: str, where: str) -> tuple[float, str]:
    if isinstance(value, bool):
        raise InputError(where, f"[input.{channel}] scale = {value!r}: expected a unit or a number")
    if isinstance(value, int | float):
        if not (math.isfinite(value) and value != 0):
            raise InputError(where, f"[input.{channel}] scale = {value!r}: not a finite, "
                             "non-zero number")
        return float(value), repr(value)
    text = _text(value, f"[input.{channel}] scale", where)
    factor = unit_factor(text, channel)
    if factor is None:
        known = units_of(channel)
        raise InputError(where, f"[input.{channel}] scale = {text!r}: unknown unit (known: "
                         f"{', '.join(known)}, or a number){did_you_mean(text, known)}")
    return factor, text


def _offset(value: object, channel: str, where: str) -> tuple[float, str]:
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        return float(value), repr(value)
    if isinstance(value, str) and value.strip().lower() == REMOVE_GRAVITY:
        if channel not in ACCEL_NAMES:
            raise InputError(where, f"[input.{channel}] offset = {value!r}: gravity is "
                             "removed from accelerations only")
        return G_MPS2, REMOVE_GRAVITY
    raise InputError(where, f"[input.{channel}] offset = {value!r}: expected a number "
                     f"(contract unit) or {REMOVE_GRAVITY!r}")


def _channel(channel: str, table: Mapping, where: str) -> ChannelMap:
    if not isinstance(table, Mapping):
        raise InputError(where, f"[input] {channel} = {table!r}: expected a table "
                         f"[input.{channel}]")
    problems = unknown_keys(table, CHANNEL_KEYS, f"[input.{channel}]")
    if problems:
        raise InputError(where, "; ".join(problems))
    kw: dict[str, object] = {}
    for key in ("topic", "column", "field", "time", "time_unit"):
        if key in table:
            kw[key] = _text(table[key], f"[input.{channel}] {key}", where)
    if not kw.get("topic") and not kw.get("column"):
        raise InputError(where, f"[input.{channel}] names neither a topic nor a column")
    if kw.get("topic") and not kw.get("field"):
        # a topic alone renames the contract's topic: its messages are the
        # contract's own (roller.AccelBlock, ...), whose times and units are fixed
        given = [k for k in ("time", "time_unit", "scale", "offset") if k in table]
        if given:
            raise InputError(where, f"[input.{channel}] topic {kw['topic']!r} without a field "
                             "is read as the contract's own message, as it is: "
                             f"{', '.join(given)} need(s) a field (the value's path in a "
                             "per-sample message, e.g. linear_acceleration.z)")
    if "time_unit" in kw and unit_factor(str(kw["time_unit"]), "time") is None:
        raise InputError(where, f"[input.{channel}] time_unit = {kw['time_unit']!r}: expected "
                         f"one of {', '.join(TIME_UNITS)}")
    if "scale" in table:
        kw["factor"], kw["scale_text"] = _scale(table["scale"], channel, where)
    if "offset" in table:
        kw["offset"], kw["offset_text"] = _offset(table["offset"], channel, where)
    return ChannelMap(channel, **kw)  # type: ignore[arg-type]


def _dialect(table: object, where: str) -> CsvDialect:
    if not isinstance(table, Mapping):
        raise InputError(where, "[input] csv: expected a table [input.csv]")
    problems = unknown_keys(table, CSV_KEYS, "[input.csv]")
    if problems:
        raise InputError(where, "; ".join(problems))
    kw: dict[str, object] = {}
    for key in ("delimiter", "decimal", "time_column", "time_format"):
        if key in table:
            kw[key] = _text(table[key], f"[input.csv] {key}", where)
    if kw.get("delimiter") is not None and len(str(kw["delimiter"])) != 1:
        raise InputError(where, f"[input.csv] delimiter = {kw['delimiter']!r}: one character")
    if kw.get("decimal") not in (None, ".", ","):
        raise InputError(where, f"[input.csv] decimal = {kw['decimal']!r}: '.' or ','")
    if kw.get("time_format") not in (None, *TIME_FORMATS):
        raise InputError(where, f"[input.csv] time_format = {kw['time_format']!r}: one of "
                         f"{', '.join(TIME_FORMATS)}")
    if "header_row" in table:
        row = table["header_row"]
        if isinstance(row, bool) or not isinstance(row, int) or row < 1:
            raise InputError(where, f"[input.csv] header_row = {row!r}: a line number >= 1")
        kw["header_row"] = row
    return CsvDialect(**kw)  # type: ignore[arg-type]


def parse_input_table(table: object, where: str, source: str = "") -> InputMap:
    """An :class:`InputMap` from an ``[input]`` table.

    Raises
    ------
    InputError
        An unknown key or channel (naming the closest known one) or a bad value,
        named with ``where`` (the file).
    """
    if not isinstance(table, Mapping):
        raise InputError(where, "input: expected a table [input]")
    problems = unknown_keys(table, TABLE_KEYS, "[input] (channels: "
                            + ", ".join(CHANNEL_NAMES) + "; and csv)")
    if problems:
        raise InputError(where, "; ".join(problems))
    channels = {name: _channel(name, table[name], where)
                for name in CHANNEL_NAMES if name in table}
    dialect = _dialect(table["csv"], where) if "csv" in table else CsvDialect()
    return InputMap(channels, dialect, source or where)


def read_input_file(path: str | os.PathLike) -> InputMap:
    """The ``[input]`` table of a profile (``--input FILE``); strict like a machine file."""
    p = Path(path)
    doc = read_toml(p, "input mapping")
    if "input" not in doc:
        found = ", ".join(sorted(doc)) or "nothing"
        raise InputError(str(p), f"no [input] table (found: {found})")
    bad = [f"unknown table [{k}]{did_you_mean(k, KNOWN_TABLES)}" for k in doc
           if k not in KNOWN_TABLES]
    if bad:
        raise InputError(str(p), "; ".join(bad))
    return parse_input_table(doc["input"], str(p), f"--input {p}")


def resolve_input(log_path: str | os.PathLike, cli_input: str | os.PathLike | None,
                  cli_machine: str | os.PathLike | None) -> InputMap | None:
    """The mapping for one log: ``--input FILE``, else the ``[input]`` table of the
    machine file in force (``--machine FILE``, else ``<stem>.machine.toml``), else None."""
    if cli_input is not None and str(cli_input) != "":
        return read_input_file(cli_input)
    if cli_machine is not None and str(cli_machine) not in ("", PAPER_KEYWORD):
        machine = Path(cli_machine)
    else:
        machine = beside_log_path(log_path)
        if not machine.is_file() or (cli_machine is not None and str(cli_machine) != ""):
            return None
    doc = read_toml(machine, "machine file")
    if "input" not in doc:
        return None
    return parse_input_table(doc["input"], str(machine), f"[input] of {machine}")
