"""The registry of log formats, ObsPy-style: each a reader module with
``NAME``, ``SUFFIXES``, ``detect`` and ``read``.

``detect(path) -> bool`` looks at the file's content (not only its name);
``read(path, machine_file=None, input_map=None) -> Recording`` reads it. :func:`read`
dispatches on content, so a renamed file still reads, and a file no format
recognizes raises :class:`~pipeline.errors.UnknownFormatError` naming the
formats supported.

Each :class:`Format` holds its content check and the name of its reader module,
which is imported when a file of that format is read, as a plugin registry
loads its plugins: the CSV reader's pandas (a fifth of a second) is not
loaded to read an MCAP log.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from ..errors import InputError, UnknownFormatError
from ..recording import Recording
from .csv import layout as csv_format
from .csv.dialect import sniff
from .input_map import resolve_input
from .mcap import reader as mcap_format


@dataclass(frozen=True)
class Format:
    """A registered format: its name and suffixes, its content check, and its
    reader module (imported by :meth:`reader`)."""

    name: str
    suffixes: tuple[str, ...]
    detect: Callable[[str | os.PathLike], bool]
    module: str

    def reader(self) -> ModuleType:
        return importlib.import_module(self.module)


#: Formats in the order they are tried.
FORMATS: tuple[Format, ...] = (
    Format(mcap_format.NAME, mcap_format.SUFFIXES, mcap_format.detect, "pipeline.io.mcap.reader"),
    Format(csv_format.NAME, csv_format.SUFFIXES, csv_format.detect, "pipeline.io.csv.reader"),
)
_CSV = FORMATS[1]


def supported() -> str:
    """The supported formats in words, e.g. ``mcap (.mcap), csv (.csv)``."""
    return ", ".join(f"{f.name} ({', '.join(f.suffixes)})" for f in FORMATS)


def detect_format(path: str | os.PathLike) -> ModuleType | None:
    """The reader module of the format whose ``detect`` accepts the file, or None."""
    for fmt in FORMATS:
        if fmt.detect(path):
            return fmt.reader()
    return None


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_file: str | os.PathLike | None = None, t_zero_ns: int | None = None) -> Recording:
    """Read one log of any registered format.

    Parameters
    ----------
    path : path-like
        An MCAP log or a CSV export, recognized by content.
    machine_file : path-like, optional
        ``--machine FILE``, passed to the format's reader.
    input_file : path-like, optional
        ``--input FILE``: an input mapping (``[input]`` table) for logs not
        written to the contract; it wins over an ``[input]`` table in the
        machine file (:func:`pipeline.io.input_map.resolve_input`).
    t_zero_ns : int, optional
        Time zero of the recording an MCAP file continues (a logger's
        rotated file): its times then count from there.

    Raises
    ------
    InputError
        The file is missing or cannot be read, or its mapping is bad.
    UnknownFormatError
        No registered format recognizes the file; the message names the formats.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(p.name, "no such file" if not p.exists() else "not a regular file")
    input_map = resolve_input(p, input_file, machine_file)
    reader = detect_format(p)
    if reader is None and input_map is not None and input_map.names_csv() and sniff(p):
        reader = _CSV.reader()  # a DAQ export under another suffix (.txt, .dat), mapped as CSV
    if reader is None:
        raise UnknownFormatError(p.name, f"unknown log format; supported: {supported()}")
    more = {} if t_zero_ns is None else {"t_zero_ns": int(t_zero_ns)}
    rec = reader.read(p, machine_file=machine_file, input_map=input_map, **more)
    # a clean channel's flags freed before the analysis holds the recording
    rec.channels = {name: ch.compact() for name, ch in rec.channels.items()}
    return rec
