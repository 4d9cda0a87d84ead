"""The registry of log formats, ObsPy-style: readers and writers by format name.

A reader is a module with ``NAME``, ``SUFFIXES``, ``detect`` and ``read``:
``detect(path) -> bool`` looks at the file's content (not only its name);
``read(path, machine_file=None, input_map=None) -> Recording`` reads it. A
format is added with :func:`register`, as the built-in MCAP and CSV formats
are below. :func:`read` dispatches on content, so a renamed file still reads,
unless ``format=`` names the format; a file no format recognizes, or a name no
format has, raises :class:`~pipeline.errors.UnknownFormatError` naming the
formats supported.

A writer is a function ``fn(path, recording, **options)``, added with
:func:`register_writer`; :func:`write` dispatches to it by format name, or by
the file's suffix.

Each :class:`Format` holds its content check and the name of its reader module,
which is imported when a file of that format is read, as a plugin registry
loads its plugins: the CSV reader's pandas (a fifth of a second) is not
loaded to read an MCAP log. A writer may likewise be given as
``"module:function"``, imported when a file is written.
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

#: A writer: ``fn(path, recording, **options)``, or ``"module:function"`` naming one.
Writer = Callable[..., object] | str


@dataclass(frozen=True)
class Format:
    """A registered format: its name and suffixes, its content check, and its
    reader module (imported by :meth:`reader`)."""

    name: str
    suffixes: tuple[str, ...]
    detect: Callable[[str | os.PathLike], bool]
    module: str

    def reader(self) -> ModuleType:
        # by name, the plugin contract: a format registered from outside the
        # package names its module as the built-in ones do (below)
        return importlib.import_module(self.module)


#: Formats in the order they are tried (:func:`register` appends).
FORMATS: tuple[Format, ...] = ()
#: Writers by format name (:func:`register_writer`).
WRITERS: dict[str, Writer] = {}


def register(fmt: Format) -> Format:
    """Add a reader format; content detection tries it after those before it.

    Parameters
    ----------
    fmt : Format
        Its name (what ``read(..., format=name)`` asks for, in any case), its
        suffixes, its content check and its reader module's dotted name.

    Returns
    -------
    Format
        ``fmt``, registered.

    Raises
    ------
    ValueError
        A format of that name is registered already.
    """
    global FORMATS
    if _find(fmt.name) is not None:
        raise ValueError(f"format {fmt.name!r} is registered already")
    FORMATS = (*FORMATS, fmt)
    return fmt


def register_writer(name: str, fn: Writer) -> None:
    """Add (or replace) the writer of format ``name``.

    Parameters
    ----------
    name : str
        The format's name, as ``write(..., format=name)`` asks for it (any case).
    fn : callable or str
        ``fn(path, recording, **options)``, or ``"module:function"`` naming
        it, imported when a file is first written in that format.
    """
    WRITERS[name.lower()] = fn


def supported() -> str:
    """The supported formats in words, e.g. ``mcap (.mcap), csv (.csv)``."""
    return ", ".join(f"{f.name} ({', '.join(f.suffixes)})" for f in FORMATS)


def _find(name: str) -> Format | None:
    return next((f for f in FORMATS if f.name.lower() == name.lower()), None)


def _named(name: str, file: str) -> Format:
    """The format called ``name``, or an error naming the supported ones."""
    fmt = _find(name)
    if fmt is None:
        raise UnknownFormatError(file, f"unknown format {name!r}; supported: {supported()}")
    return fmt


def detect_format(path: str | os.PathLike) -> ModuleType | None:
    """The reader module of the format whose ``detect`` accepts the file, or None."""
    for fmt in FORMATS:
        if fmt.detect(path):
            return fmt.reader()
    return None


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_file: str | os.PathLike | None = None, t_zero_ns: int | None = None,
         format: str | None = None) -> Recording:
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
    format : str, optional
        A registered format's name (``"mcap"``, ``"csv"``; any case): the file
        is read as that format, without looking at its content or suffix.

    Raises
    ------
    InputError
        The file is missing or cannot be read, or its mapping is bad.
    UnknownFormatError
        No registered format recognizes the file, or none has the name
        ``format``; the message names the formats.
    """
    p = Path(path)
    named = None if format is None else _named(format, p.name)
    if not p.is_file():
        raise InputError(p.name, "no such file" if not p.exists() else "not a regular file")
    input_map = resolve_input(p, input_file, machine_file)
    reader = named.reader() if named is not None else detect_format(p)
    if reader is None and input_map is not None and input_map.names_csv() and sniff(p):
        # a DAQ export under another suffix (.txt, .dat), mapped as CSV
        reader = _named(csv_format.NAME, p.name).reader()
    if reader is None:
        raise UnknownFormatError(p.name, f"unknown log format; supported: {supported()}")
    more = {} if t_zero_ns is None else {"t_zero_ns": int(t_zero_ns)}
    rec = reader.read(p, machine_file=machine_file, input_map=input_map, **more)
    # a clean channel's flags freed before the analysis holds the recording
    rec.channels = {name: ch.compact() for name, ch in rec.channels.items()}
    return rec


def write(path: str | os.PathLike, recording: Recording, format: str | None = None,
          **options) -> None:
    """Write ``recording`` in a registered writer's format.

    Parameters
    ----------
    path : path-like
        The file to write; its folder must exist.
    recording : Recording
        What to write.
    format : str, optional
        A registered writer's name (``"mcap"``, ``"csv"``; any case); by
        default the format whose suffixes include ``path``'s.
    **options
        Passed to the writer (e.g. ``encoding="protobuf"`` for MCAP,
        ``machine_file=False`` for CSV).

    Raises
    ------
    UnknownFormatError
        No writer has the name ``format``, or none writes ``path``'s suffix;
        the message names the writers.
    """
    p = Path(path)
    if format is None:
        fmt = next((f for f in FORMATS if p.suffix.lower() in f.suffixes), None)
        format = fmt.name if fmt is not None else ""
    fn = WRITERS.get(format.lower())
    if fn is None:
        what = f"no writer for format {format!r}" if format else f"no writer for {p.suffix!r} files"
        raise UnknownFormatError(p.name, f"{what}; writers: {', '.join(WRITERS)}")
    if isinstance(fn, str):  # "module:function", the plugin contract (register_writer)
        module, _, name = fn.partition(":")
        fn = getattr(importlib.import_module(module), name)
    fn(p, recording, **options)


# The built-in formats register as a plugin would, by module name, so that the
# contract a format from outside the package relies on is the one every read
# goes through; the modules are .mcap.reader, .csv.reader, .mcap.writer and
# .csv.writer beside this file.
register(Format(mcap_format.NAME, mcap_format.SUFFIXES, mcap_format.detect,
                "pipeline.io.mcap.reader"))
register(Format(csv_format.NAME, csv_format.SUFFIXES, csv_format.detect,
                "pipeline.io.csv.reader"))
register_writer(mcap_format.NAME, "pipeline.io.mcap.writer:write_mcap")
register_writer(csv_format.NAME, "pipeline.io.csv.writer:write_csv")
