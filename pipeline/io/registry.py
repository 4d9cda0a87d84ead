"""The registry of log formats: each a module with ``NAME``, ``detect`` and ``read``.

``detect(path) -> bool`` looks at the file's content (not only its name);
``read(path, machine_file=None, input_map=None) -> Recording`` reads it. :func:`read`
dispatches on content, so a renamed file still reads, and a file no format
recognizes raises :class:`~pipeline.errors.UnknownFormatError` naming the
formats supported.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import ModuleType

from ..errors import InputError, UnknownFormatError
from ..recording import Recording
from . import csv_reader, mcap_reader
from .input_map import resolve_input

#: Formats in the order they are tried.
FORMATS: tuple[ModuleType, ...] = (mcap_reader, csv_reader)


def supported() -> str:
    """The supported formats in words, e.g. ``mcap (.mcap), csv (.csv)``."""
    return ", ".join(f"{m.NAME} ({', '.join(m.SUFFIXES)})" for m in FORMATS)


def detect_format(path: str | os.PathLike) -> ModuleType | None:
    """The format module whose ``detect`` accepts the file, or None."""
    for fmt in FORMATS:
        if fmt.detect(path):
            return fmt
    return None


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_file: str | os.PathLike | None = None) -> Recording:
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
    fmt = detect_format(p)
    if fmt is None and input_map is not None and input_map.names_csv() and csv_reader.sniff(p):
        fmt = csv_reader  # a DAQ export under another suffix (.txt, .dat), mapped as CSV
    if fmt is None:
        raise UnknownFormatError(p.name, f"unknown log format; supported: {supported()}")
    rec = fmt.read(p, machine_file=machine_file, input_map=input_map)
    # a clean channel's flags freed before the analysis holds the recording
    rec.channels = {name: ch.compact() for name, ch in rec.channels.items()}
    return rec
