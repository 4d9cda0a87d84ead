"""A forgiving linear scan of an MCAP file's records.

The official readers stop at the first damaged byte. A field log can be cut
short (power loss) or carry a damaged chunk, and the good data beside the damage
must survive. This scan reads the records one at a time with the ``mcap``
library's record classes, bounds every declared length by the bytes that are
really there (a damaged length never allocates), and decompresses each chunk
on its own, so that:

- a file cut short yields every record completed before the cut;
- a chunk that fails its CRC or does not decompress is skipped whole;
- an unreadable top-level record ends the scan unless the chunk index of an
  intact summary says where the next chunk starts;
- the schemas and channels repeated in an intact summary are known up front
  (:func:`summary_definitions`), so a damaged first chunk does not make every
  later message undecodable.

Problems are returned as :class:`ScanIssue` objects for the reader to word.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

import lz4.frame
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    Metadata,
    Schema,
)

MAGIC = b"\x89MCAP0\r\n"
_PREFIX = struct.Struct("<BQ")
_MESSAGE = struct.Struct("<HIQQ")  # channel_id, sequence, log_time, publish_time
_MESSAGE_OP = int(Opcode.MESSAGE)
_DEFINITION_OPS = (int(Opcode.SCHEMA), int(Opcode.CHANNEL))
#: Largest decompressed chunk accepted (bytes): far above any logger's chunk.
MAX_CHUNK_BYTES = 1 << 30
# What a damaged record or chunk can raise while being parsed.
PARSE_ERRORS = (McapError, struct.error, UnicodeDecodeError, ValueError, EOFError,
                IndexError, OverflowError, MemoryError, zstandard.ZstdError, RuntimeError)


@dataclass(frozen=True)
class ScanIssue:
    """A problem found by the scan.

    ``kind`` is ``truncated`` (data section cut short), ``summary_cut`` (cut
    after the data), ``corrupt_chunk``, ``bad_record`` or ``bad_tail``.
    ``start_ns``/``end_ns`` give the log-time range lost, when known;
    ``after_ns`` the log time of the last message read before the problem
    (None when there was none), for problems that carry no time of their own.
    """

    kind: str
    message: str
    offset: int
    start_ns: int | None = None
    end_ns: int | None = None
    after_ns: int | None = None


@dataclass
class ScanState:
    """What the scan learned besides the records.

    ``offset`` is the byte offset of the record last yielded (of its chunk, for
    a record inside a chunk); ``last_ns`` the log time of the last message
    yielded (of a chunk's last message once the chunk's records are out).
    """

    size: int
    issues: list[ScanIssue]
    data_end: bool = False
    footer: bool = False
    chunks: int = 0
    compressions: set[str] = field(default_factory=set)
    offset: int = 0
    last_ns: int | None = None

    def issue(self, kind: str, message: str, offset: int, **times: int | None) -> None:
        """Record a problem; it carries the time of the last message read before it."""
        self.issues.append(ScanIssue(kind, message, offset, after_ns=self.last_ns, **times))


def _summary(fh: BinaryIO, size: int) -> list[tuple[int, bytes]]:
    """``(opcode, body)`` of the summary section's records, if the file is whole."""
    try:
        if size < 2 * len(MAGIC) + 29:
            return []
        fh.seek(size - len(MAGIC))
        if fh.read(len(MAGIC)) != MAGIC:
            return []
        fh.seek(size - len(MAGIC) - 29)
        raw = fh.read(29)
        opcode, length = _PREFIX.unpack_from(raw)
        if opcode != Opcode.FOOTER or length != 20:
            return []
        footer = Footer.read(ReadDataStream(io.BytesIO(raw[9:])))
        start, end = footer.summary_start, size - len(MAGIC) - 29
        if not 0 < start < end:
            return []
        fh.seek(start)
        buf = fh.read(end - start)
        out, pos = [], 0
        while pos + 9 <= len(buf):
            opcode, length = _PREFIX.unpack_from(buf, pos)
            out.append((opcode, buf[pos + 9:pos + 9 + length]))
            pos += 9 + length
        return out
    except PARSE_ERRORS + (OSError,):
        return []


#: The summary's records, for a reader that needs only the summary (:mod:`.probe`).
summary_records = _summary


def _chunk_offsets(fh: BinaryIO, size: int) -> list[int]:
    """Chunk start offsets from the summary's chunk index, if the file is whole."""
    out = []
    for opcode, body in _summary(fh, size):
        if opcode == Opcode.CHUNK_INDEX:
            try:
                out.append(ChunkIndex.read(ReadDataStream(io.BytesIO(body))).chunk_start_offset)
            except PARSE_ERRORS:
                continue
    return sorted(o for o in out if 0 < o < size)


def summary_definitions(fh: BinaryIO, size: int) -> list[Schema | Channel]:
    """The Schema and Channel records repeated in an intact summary section.

    Known before the scan, they keep the messages decodable when the chunk that
    first defined them is damaged. The file position is restored.
    """
    here = fh.tell()
    out = []
    try:
        for opcode, body in _summary(fh, size):
            if opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                try:
                    out.append(_parse(opcode, body))
                except PARSE_ERRORS:
                    continue
    finally:
        fh.seek(here)
    return out


def _ends_with_magic(fh: BinaryIO, size: int) -> bool:
    """True when the file ends with the closing magic (it was not cut short)."""
    here = fh.tell()
    try:
        fh.seek(max(0, size - len(MAGIC)))
        return size >= 2 * len(MAGIC) and fh.read(len(MAGIC)) == MAGIC
    finally:
        fh.seek(here)


def _decompress(chunk: Chunk) -> bytes:
    """Chunk records' bytes, with the declared size and CRC checked."""
    n = chunk.uncompressed_size
    if n > MAX_CHUNK_BYTES:
        raise ValueError(f"declared uncompressed size {n} bytes is not believable")
    if chunk.compression == "zstd":
        declared = zstandard.frame_content_size(chunk.data)
        if declared > n:
            raise ValueError("zstd frame larger than the chunk's declared size")
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=n)
    elif chunk.compression == "lz4":
        data = lz4.frame.LZ4FrameDecompressor().decompress(chunk.data, max_length=n)
    elif chunk.compression == "":
        data = chunk.data
    else:
        raise ValueError(f"unknown chunk compression {chunk.compression!r}")
    if len(data) != n:
        raise ValueError(f"chunk holds {len(data)} bytes, declares {n}")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("chunk CRC mismatch")
    return data


def _parse(opcode: int, body: bytes):
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == Opcode.MESSAGE:
        if len(body) < 22:
            raise ValueError("message record too short")
        return Message.read(stream, len(body))
    if opcode == Opcode.SCHEMA:
        return Schema.read(stream)
    if opcode == Opcode.CHANNEL:
        return Channel.read(stream)
    if opcode == Opcode.METADATA:
        return Metadata.read(stream)
    if opcode == Opcode.CHUNK:
        return Chunk.read(stream)
    if opcode == Opcode.DATA_END:
        return DataEnd.read(stream)
    if opcode == Opcode.FOOTER:
        return Footer.read(stream)
    return None  # headers, indexes, statistics, attachments: not needed


def _chunk_records(data: bytes) -> list:
    """Schema, Channel and Message records of a decompressed chunk."""
    out, pos, n = [], 0, len(data)
    view = memoryview(data)
    # The bulk of a log, a few hundred thousand messages an hour: the loop keeps
    # its names local, compares plain ints (an IntEnum member costs an attribute
    # lookup each time) and builds each Message positionally.
    prefix, header, append = _PREFIX.unpack_from, _MESSAGE.unpack_from, out.append
    message, definitions, header_size = _MESSAGE_OP, _DEFINITION_OPS, _MESSAGE.size
    while pos < n:
        if pos + 9 > n:
            raise ValueError("record prefix cut inside chunk")
        opcode, length = prefix(data, pos)
        if length > n - pos - 9:
            raise ValueError("record longer than its chunk")
        if opcode == message:
            if length < header_size:
                raise ValueError("message record too short")
            cid, seq, log_time, pub = header(data, pos + 9)
            # Message(channel_id, log_time, data, publish_time, sequence)
            append(Message(cid, log_time, data[pos + 31:pos + 9 + length], pub, seq))
        elif opcode in definitions:
            append(_parse(opcode, bytes(view[pos + 9:pos + 9 + length])))
        pos += 9 + length
    return out


def _past_damage(fh: BinaryIO, state: ScanState, pos: int, length: int,
                 resync: list[int] | None) -> int | None:
    """A record at ``pos`` declares more bytes than the file has left: where the
    scan resumes (the next chunk, ``fh`` moved there), or None when it cannot.
    The issue is noted either way."""
    size = state.size
    if state.data_end:
        state.issue("summary_cut", f"summary section cut short at byte {pos}", pos)
        return None
    nxt = next((o for o in resync or () if o > pos), None)
    whole = _ends_with_magic(fh, size)
    what = (f"record at byte {pos} declares {length} bytes, only {size - pos - 9} left"
            + ("" if not whole else " in a file that ends properly: a damaged record"))
    if nxt is None:
        state.issue("truncated", what + ("; the rest cannot be read" if whole else ""), pos)
        return None
    state.issue("bad_record", f"{what}; resuming at the next chunk (byte {nxt})", pos)
    fh.seek(nxt)
    return nxt


def _chunk_contents(rec: Chunk, rec_pos: int, state: ScanState) -> list:
    """The records of a chunk (none when it is corrupt: the issue is noted)."""
    state.chunks += 1
    state.compressions.add(rec.compression or "none")
    try:
        records = _chunk_records(_decompress(rec))
    except PARSE_ERRORS as err:
        state.issue("corrupt_chunk", f"chunk at byte {rec_pos} skipped: {err}", rec_pos,
                    start_ns=rec.message_start_time, end_ns=rec.message_end_time)
        return []
    state.offset = rec_pos
    return records


def scan_records(fh: BinaryIO, state: ScanState) -> Iterator[object]:
    """Schema, Channel, Message and Metadata records in file order.

    ``fh`` is positioned after the magic. Problems go to ``state.issues``;
    ``state.data_end`` / ``state.footer`` tell how far the file is whole.
    """
    size = state.size
    resync: list[int] | None = None
    pos = fh.tell()
    while True:
        prefix = fh.read(9)
        if len(prefix) < 9:
            if not state.data_end:
                state.issue("truncated", "file ends inside the data section (cut short)", pos)
            elif not state.footer:
                state.issue("summary_cut", f"file ends after the data, inside the summary, "
                            f"at byte {pos}", pos)
            return
        opcode, length = _PREFIX.unpack(prefix)
        if length > size - pos - 9:
            if resync is None and not state.data_end:
                resync = _chunk_offsets(fh, size)
            pos = _past_damage(fh, state, pos, length, resync)
            if pos is None:
                return
            continue
        body = fh.read(length)
        rec_pos, pos = pos, pos + 9 + length
        try:
            rec = _parse(opcode, body)
        except PARSE_ERRORS as err:
            state.issue("bad_record", f"unreadable record (opcode {opcode:#x}) at byte "
                        f"{rec_pos}: {err}", rec_pos)
            continue
        if rec is None:
            continue
        if isinstance(rec, Chunk):
            records = _chunk_contents(rec, rec_pos, state)
            yield from records
            for r in reversed(records):  # the chunk's last message: usually its last record
                if isinstance(r, Message):
                    state.last_ns = r.log_time
                    break
        elif isinstance(rec, DataEnd):
            state.data_end = True
        elif isinstance(rec, Footer):
            state.footer = True
            if fh.read(len(MAGIC)) != MAGIC:
                state.issue("bad_tail", f"no closing magic after the footer at byte {pos}",
                            pos)
            return
        else:
            state.offset = rec_pos
            yield rec
            if isinstance(rec, Message):
                state.last_ns = rec.log_time
