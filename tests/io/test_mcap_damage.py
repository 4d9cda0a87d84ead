"""Logs cut short or damaged: every complete message before the damage survives."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from mcap.records import Message

import pipeline.io as pio
from pipeline.errors import InputError, PipelineError, UnknownFormatError
from pipeline.io.mcap.scan import _chunk_records
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import MachineError
from pipeline.recording import FLAG_CLIPPED, FLAG_DROPPED, FLAG_TRUNCATED

from .conftest import make_recording, same_values


def _abs_ns(rec, ch):
    return rec.t0_ns + round(ch.t0_s * 1e9)


def assert_prefix(full, part):
    """Every channel of ``part`` is a prefix of the same channel of ``full``."""
    for name, ch in part.channels.items():
        ref = full.channels[name]
        assert _abs_ns(part, ch) == _abs_ns(full, ref)
        # Channels cut earlier than others are padded, flagged truncated.
        cut = ch.flags & FLAG_TRUNCATED != 0
        n = len(ch) - int(cut.sum())
        assert not cut[:n].any()
        if cut.any():
            assert ch.times_s()[n] >= part.complete_until_s - 1e-9
        assert np.isnan(ch.values[cut]).all()
        assert n <= len(ref)
        assert same_values(ch.values[:n], ref.values[:n])
        # Clipping depends on the extremes seen, so compare the other flags.
        assert np.array_equal(ch.flags[:n] & ~FLAG_CLIPPED, ref.flags[:n] & ~FLAG_CLIPPED)
    if part.speed is not None:
        t_part = part.t0_ns + np.round(part.speed.t_s * 1e9)
        t_full = full.t0_ns + np.round(full.speed.t_s * 1e9)
        n = part.speed.t_s.size
        assert np.array_equal(t_part, t_full[:n])
        assert np.array_equal(part.speed.rpm, full.speed.rpm[:n])


@pytest.fixture(scope="module", params=[("protobuf", "zstd", True), ("json", "lz4", True),
                                        ("json", "none", False)])
def full_log(request, tmp_path_factory):
    enc, comp, chunked = request.param
    path = tmp_path_factory.mktemp("full") / "full.mcap"
    write_mcap(path, make_recording(duration_s=2.0, nan_at=(17,), dropped=((400, 500),)),
               encoding=enc, compression=comp, chunked=chunked, chunk_size=8192)
    return path, pio.read(path)


def test_truncation_at_many_cut_points(full_log, tmp_path):
    path, full = full_log
    data = path.read_bytes()
    cuts = np.unique(np.linspace(0, len(data) - 1, 50).astype(int))
    recovered = []
    for cut in cuts:
        part_path = tmp_path / "part.mcap"
        part_path.write_bytes(data[:cut])
        try:
            part = pio.read(part_path, machine_file="paper")
        except (InputError, UnknownFormatError, MachineError) as err:
            assert isinstance(err, PipelineError | MachineError)
            recovered.append(0)
            continue
        assert_prefix(full, part)
        if part.complete_until_s is None:
            # Cut inside the summary: the data section is whole.
            assert {n: len(c) for n, c in part.channels.items()} == {
                n: len(c) for n, c in full.channels.items()}
        else:
            assert any("data end early" in str(w) for w in part.warnings)
            ends = [c.t0_s + (len(c) - c.count(FLAG_TRUNCATED)) / c.rate_hz
                    for c in part.channels.values()] or [part.speed.t_s[-1]]
            assert part.complete_until_s == pytest.approx(min(ends))
            # After the padding every channel covers the same span.
            lengths = [c.t_end_s for c in part.channels.values()]
            assert max(lengths, default=0) - min(lengths, default=0) < 0.011
        recovered.append(sum(len(c) for c in part.channels.values()))
    # More of the file means at least as much data, and the late cuts get most of it.
    assert recovered == sorted(recovered)
    assert recovered[-1] >= 0.7 * sum(len(c) for c in full.channels.values())


def _chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of top-level Chunk records (opcode 0x06)."""
    out, pos = [], 8
    while pos + 9 <= len(data):
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == 0x06:
            out.append(pos)
        if op == 0x0F:  # data end
            break
        pos += 9 + length
    return out


@pytest.mark.parametrize("compression", ["zstd", "lz4", "none"])
def test_corrupt_chunk_in_the_middle_is_skipped(tmp_path, compression):
    rec = make_recording(duration_s=3.0)
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding="protobuf", compression=compression, chunk_size=8192)
    data = bytearray(path.read_bytes())
    offsets = _chunk_offsets(bytes(data))
    assert len(offsets) >= 5
    mid = offsets[len(offsets) // 2]
    # Damage the middle of the chunk's payload (its CRC no longer matches).
    length = struct.unpack_from("<Q", data, mid + 1)[0]
    for i in range(mid + 9 + length // 2, mid + 9 + length // 2 + 16):
        data[i] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    back = pio.read(bad)
    text = "\n".join(str(w) for w in back.warnings)
    assert "chunk at byte" in text and "skipped" in text and "lost" in text
    for name, ch in rec.channels.items():
        got = back.channels[name]
        assert len(got) == len(ch)  # the file end is intact
        lost = got.flags == FLAG_DROPPED
        assert lost.any(), name
        # Outside the lost blocks the data are exactly the original.
        assert same_values(got.values[~lost], ch.values[~lost])
        assert lost.sum() % 100 == 0  # whole blocks
    assert back.complete_until_s is None


def test_huge_declared_length_does_not_allocate(tmp_path):
    rec = make_recording(duration_s=2.0)
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding="json", chunk_size=8192)
    data = bytearray(path.read_bytes())
    offsets = _chunk_offsets(bytes(data))
    mid = offsets[len(offsets) // 2]
    struct.pack_into("<Q", data, mid + 1, 2**62)  # record length field
    bad = tmp_path / "huge.mcap"
    bad.write_bytes(bytes(data))
    back = pio.read(bad)
    text = "\n".join(str(w) for w in back.warnings)
    assert "declares" in text and "resuming at the next chunk" in text
    # Later chunks were found again through the summary's chunk index.
    for name, ch in rec.channels.items():
        assert len(back.channels[name]) == len(ch)
        assert back.channels[name].count(FLAG_DROPPED) > 0


def test_huge_uncompressed_size_is_not_believed(tmp_path):
    rec = make_recording(duration_s=2.0)
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding="json", compression="zstd", chunk_size=8192)
    data = bytearray(path.read_bytes())
    mid = _chunk_offsets(bytes(data))[2]
    struct.pack_into("<Q", data, mid + 9 + 16, 2**40)  # uncompressed_size field
    bad = tmp_path / "size.mcap"
    bad.write_bytes(bytes(data))
    back = pio.read(bad)
    assert any("not believable" in str(w) for w in back.warnings)
    assert all(len(back.channels[n]) == len(c) for n, c in rec.channels.items())


@pytest.mark.parametrize("content", [b"", b"\x89MCAP0\r\n", b"\x89MCAP0\r\n" + b"\x00" * 5,
                                     b"\x89MCAP0\r\n" + bytes(range(256)) * 4])
def test_garbage_after_magic_is_an_input_error(tmp_path, content):
    path = tmp_path / "g.mcap"
    path.write_bytes(content)
    with pytest.raises(InputError):
        pio.read(path, machine_file="paper")


def test_chunk_messages_keep_every_field():
    # the chunk scan builds mcap's Message positionally (its field order is the
    # pinned library's): each field must land where it belongs
    body = struct.pack("<HIQQ", 7, 123456, 10**18 + 5, 10**18 + 9) + b"payload"
    chunk = struct.pack("<BQ", 0x05, len(body)) + body
    (msg,) = _chunk_records(chunk)
    assert isinstance(msg, Message)
    assert (msg.channel_id, msg.sequence, msg.log_time, msg.publish_time, msg.data) == \
        (7, 123456, 10**18 + 5, 10**18 + 9, b"payload")
