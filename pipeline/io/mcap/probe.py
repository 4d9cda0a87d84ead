"""What an MCAP log's header says, without reading its messages: the machine
and the span of its log times.

Enough to tell whether consecutive files are one recording cut by the
logger's rotation (:mod:`pipeline.rotation`) before any file is read in full.
With an intact summary, only the summary, its statistics and the ``roller``
metadata record are read (a few kB at the end of the file); without one (a
file cut short, or written without summary), the top-level records are
walked by their length prefixes, each chunk's time span read from its first
16 bytes and its body skipped.

Log times trail the samples by up to a block (contract section 1), and do
so alike in both files of a rotation, so the gap between one file's last log
time and the next file's first is the gap between their samples to within a
block: far below the 5 s that tell a rotation from a new recording.
"""

from __future__ import annotations

import io
import os
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Metadata, MetadataIndex, Statistics

from ...errors import PipelineError
from ...model.machine import MachineError
from ..machine_file import resolve_machine
from ..regular import open_regular
from .collect import METADATA_NAME
from .scan import MAGIC, PARSE_ERRORS, summary_records

_PREFIX = struct.Struct("<BQ")
_SPAN = struct.Struct("<QQ")  # a chunk's message_start_time, message_end_time
_LOG_TIME = struct.Struct("<Q")  # a message's log_time, at byte 6 of its body
#: Bytes of a top-level message record's body read for its log time.
_MESSAGE_HEAD = 14


@dataclass(frozen=True)
class Header:
    """The machine and time span of one MCAP log, from its header.

    Attributes
    ----------
    path : str
    first_ns, last_ns : int
        Log times of the file's first and last message (ns since the epoch).
    machine : dict
        The machine parameters the file is analysed with (``Machine`` fields),
        for comparison with the next file's.
    machine_id : str
    """

    path: str
    first_ns: int
    last_ns: int
    machine: dict
    machine_id: str


def probe(path: str | os.PathLike, machine_file: str | os.PathLike | None = None
          ) -> Header | None:
    """The header of an MCAP log, or None when it has none to go by (not MCAP,
    unreadable, no message, no machine parameters): such a file is a
    recording of its own, and its reading says what is wrong with it."""
    p = Path(path)
    try:
        with open_regular(p) as fh:
            size = os.fstat(fh.fileno()).st_size
            if fh.read(len(MAGIC)) != MAGIC:
                return None
            span, metadata = _from_summary(fh, size)
            if span is None:
                span, metadata = _walk(fh, size)
    except (OSError, PipelineError):
        return None
    if span is None or span[1] <= 0:  # no message, or no log times to go by
        return None
    try:
        machine, _ = resolve_machine(p, machine_file, metadata)
    except (PipelineError, MachineError):
        return None
    # as the contract's decimal strings: NaN (undeclared) compares equal to itself
    return Header(str(p), int(span[0]), int(span[1]), dict(machine.to_mapping()),
                  str(machine.machine_id))


def _read_record(fh: BinaryIO, offset: int, size: int) -> tuple[int, bytes] | None:
    """``(opcode, body)`` of the record at ``offset``, if it lies within the file."""
    if offset + 9 > size:
        return None
    fh.seek(offset)
    opcode, length = _PREFIX.unpack(fh.read(9))
    if length > size - offset - 9:
        return None
    return opcode, fh.read(length)


def _metadata(body: bytes) -> dict | None:
    rec = Metadata.read(ReadDataStream(io.BytesIO(body)))
    return dict(rec.metadata) if rec.name == METADATA_NAME else None


def _from_summary(fh: BinaryIO, size: int):
    """``((first_ns, last_ns), roller metadata)`` from an intact summary with
    statistics, else ``(None, None)``."""
    span, metadata = None, None
    try:
        for opcode, body in summary_records(fh, size):
            if opcode == Opcode.STATISTICS:
                st = Statistics.read(ReadDataStream(io.BytesIO(body)))
                if st.message_count:
                    span = (st.message_start_time, st.message_end_time)
            elif opcode == Opcode.METADATA_INDEX and metadata is None:
                idx = MetadataIndex.read(ReadDataStream(io.BytesIO(body)))
                if idx.name == METADATA_NAME:
                    rec = _read_record(fh, idx.offset, size)
                    if rec is not None and rec[0] == Opcode.METADATA:
                        metadata = _metadata(rec[1])
    except PARSE_ERRORS:
        return None, None
    return span, metadata


def _walk(fh: BinaryIO, size: int):
    """``((first_ns, last_ns), roller metadata)`` from the top-level records,
    each chunk's body skipped; a damaged or cut record ends the walk (what
    was seen before it stands)."""
    first = last = None
    metadata = None
    pos = len(MAGIC)
    while pos + 9 <= size:
        fh.seek(pos)
        opcode, length = _PREFIX.unpack(fh.read(9))
        if length > size - pos - 9 or opcode in (Opcode.DATA_END, Opcode.FOOTER):
            break
        times: tuple[int, ...] = ()
        try:
            if opcode == Opcode.CHUNK and length >= _SPAN.size:
                times = tuple(t for t in _SPAN.unpack(fh.read(_SPAN.size)) if t > 0)
            elif opcode == Opcode.MESSAGE and length >= _MESSAGE_HEAD:
                times = _LOG_TIME.unpack(fh.read(_MESSAGE_HEAD)[6:14])
            elif opcode == Opcode.METADATA and metadata is None:
                metadata = _metadata(fh.read(length))
        except PARSE_ERRORS:
            break
        if times:
            first = min(times) if first is None else min(first, *times)
            last = max(times) if last is None else max(last, *times)
        pos += 9 + length
    return (None if first is None else (first, last)), metadata
