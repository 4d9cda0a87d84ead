"""The bad-input corpus: small logs built by the tests, damaged on purpose.

Good logs come from the project's writers (:func:`write_mcap`, :func:`write_csv`)
on a small synthetic :class:`Recording`; malformed layouts and payloads are
written with the official ``mcap`` Writer (:func:`write_raw`). Nothing here is
committed as a binary.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from pipeline.io.mcap import schemas
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import (
    ACCEL_CHANNELS,
    ACCEL_TOPICS,
    PASS_TOPIC,
    SPEED_TOPIC,
    Channel,
    PassMarker,
    Recording,
    SpeedSeries,
)

#: 2025-06-15T15:06:40Z, the synthetic logs' first sample.
T0_NS = 1_750_000_000_000_000_000
RATE_HZ = 1000.0
BLOCK = 100  # samples per AccelBlock
DURATION_S = 2.0
N_SAMPLES = int(DURATION_S * RATE_HZ)
SPEED_HZ = 50.0
TOPIC_OF = {name: topic for topic, name in ACCEL_TOPICS.items()}


def synthetic(duration_s: float = DURATION_S, channels: Iterable[str] = ACCEL_CHANNELS,
              speed: bool = True, machine: Machine | None = None) -> Recording:
    """Tones on each accelerometer channel (no invalid samples), a speed ramp, one pass."""
    n = int(round(duration_s * RATE_HZ))
    t = np.arange(n) / RATE_HZ
    chans = {}
    for k, name in enumerate(ACCEL_CHANNELS):
        if name in channels:
            v = (4.0 * np.sin(2 * np.pi * (17 + 5 * k) * t) + 0.5 * np.cos(2 * np.pi * 3 * t)
                 ).astype(np.float32)
            chans[name] = Channel(name, 0.0, RATE_HZ, v, np.zeros(n, np.uint8))
    t_sp = np.arange(0.0, duration_s, 1.0 / SPEED_HZ)
    sp = SpeedSeries(t_sp, 1500.0 + 100.0 * t_sp) if speed else None
    return Recording(source="synthetic.mcap", path="synthetic.mcap", sha256="", format="mcap",
                     t0_ns=T0_NS, machine=machine or Machine.paper(), machine_source="test",
                     channels=chans, speed=sp,
                     pass_markers=[PassMarker(0.2, 1, "start"), PassMarker(1.8, 1, "end")])


def good_mcap(path: Path, rec: Recording | None = None, **options) -> Path:
    """A contract log from the project's writer; 8 KiB chunks by default."""
    opts = {"encoding": "json", "compression": "zstd", "chunk_size": 8192,
            "block_samples": BLOCK, **options}
    write_mcap(path, rec if rec is not None else synthetic(), **opts)
    return path


# -- messages as the contract's logger writes them ---------------------------------------
def accel_payload(t0_ns, rate_hz, samples, seq) -> dict:
    return {"t0_ns": t0_ns, "rate_hz": rate_hz, "samples": samples, "seq": seq}


def contract_messages(rec: Recording | None = None) -> list[list]:
    """``[topic, payload, log_time]`` of a whole log, in log-time order (payloads as
    Python objects, so that a test can damage one before it is encoded)."""
    rec = rec if rec is not None else synthetic()
    out = []
    for name, ch in rec.channels.items():
        for seq, i0 in enumerate(range(0, len(ch), BLOCK)):
            samples = [float(x) for x in ch.values[i0:i0 + BLOCK]]
            t0 = rec.t0_ns + round((ch.t0_s + i0 / ch.rate_hz) * 1e9)
            out.append([TOPIC_OF[name], accel_payload(t0, ch.rate_hz, samples, seq),
                        t0 + round(BLOCK / ch.rate_hz * 1e9)])
    if rec.speed is not None:
        for t, rpm in zip(rec.speed.t_s, rec.speed.rpm, strict=True):
            t_ns = rec.t0_ns + round(t * 1e9)
            out.append([SPEED_TOPIC, {"t_ns": t_ns, "rpm": float(rpm)}, t_ns])
    for m in rec.pass_markers:
        t_ns = rec.t0_ns + round(m.t_s * 1e9)
        out.append([PASS_TOPIC, {"t_ns": t_ns, "pass": m.pass_no, "event": m.event}, t_ns])
    out.sort(key=lambda m: m[2])
    return out


def write_raw(path: Path, messages: list[list], *, metadata: dict | None = None,
              schema_encoding: str | dict = "jsonschema", schema_names: dict | None = None,
              chunked: bool = True, summary: bool = True, encoding: str = "json",
              compression: str = "none", chunk_size: int = 4096) -> Path:
    """A JSON-encoded log written with the official mcap Writer.

    ``messages``: ``[topic, payload, log_time]`` or ``[topic, payload, log_time,
    publisher]`` (publishers other than 0 get channels of their own on the same
    topic); a payload that is ``bytes`` is
    written as is, anything else as ``json.dumps(payload)``. ``metadata``: the
    ``roller`` record (default: the paper machine). ``encoding="protobuf"``
    serializes the payload dicts with the contract's protobuf schema instead
    (``schema_encoding`` is then ``protobuf``). ``schema_encoding`` (one for
    all, or per topic with ``jsonschema`` for the rest) and ``schema_names``
    override the schema per topic.
    """
    from pipeline.io.mcap.reader import EXPECTED_SCHEMA

    names = {**EXPECTED_SCHEMA, **(schema_names or {})}
    with open(path, "wb") as fh:
        w = Writer(fh, chunk_size=chunk_size, compression=COMPRESSION[compression],
                   use_chunking=chunked, repeat_channels=summary, repeat_schemas=summary,
                   use_statistics=summary, use_summary_offsets=summary,
                   index_types=IndexType.ALL if summary else IndexType.NONE)
        w.start(profile="", library="reliability-corpus")
        meta = Machine.paper().to_mapping() if metadata is None else metadata
        if meta:
            w.add_metadata("roller", {str(k): str(v) for k, v in meta.items()})
        channel_ids: dict[tuple[str, int], int] = {}
        for topic, publisher in dict.fromkeys((m[0], _publisher(m)) for m in messages):
            name = names[topic]
            enc = (schema_encoding.get(topic, "jsonschema") if isinstance(schema_encoding, dict)
                   else schema_encoding)
            if encoding == "protobuf":
                data, enc = schemas.file_descriptor_set_bytes(), "protobuf"
            else:
                data = (schemas.json_schema_bytes(name) if name in schemas.JSON_SCHEMAS
                        else b"{}")
            sid = w.register_schema(name, enc, data)
            channel_ids[topic, publisher] = w.register_channel(topic, encoding, sid)
        for seq, (topic, payload, log_time, *_) in enumerate(messages):
            data = (payload if isinstance(payload, bytes) else
                    _protobuf(names[topic], payload) if encoding == "protobuf" else
                    json.dumps(payload).encode())
            w.add_message(channel_ids[topic, _publisher(messages[seq])], log_time=max(0, int(log_time)), data=data,
                          publish_time=max(0, int(log_time)), sequence=seq)
        w.finish()
    return path


def _publisher(message: list) -> int:
    """A message's publisher: its 4th element when given (a second MCAP channel on
    the same topic), else 0."""
    return int(message[3]) if len(message) > 3 else 0


COMPRESSION = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
               "lz4": CompressionType.LZ4}


def _protobuf(schema_name: str, payload: dict) -> bytes:
    msg = schemas.message_class(schema_name)()
    for key, value in payload.items():
        if key == "samples":  # JSON null is NaN in protobuf
            msg.samples.extend(float("nan") if v is None else v for v in value)
        else:
            setattr(msg, key, value)
    return msg.SerializeToString()


# -- byte-level damage ------------------------------------------------------------------
def record_offsets(data: bytes, opcode: int | None = None) -> list[tuple[int, int, int]]:
    """``(offset, opcode, length)`` of the top-level records after the magic."""
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, pos)
        if opcode is None or op == opcode:
            out.append((pos, op, length))
        pos += 9 + length
    return out


CHUNK, DATA_END, FOOTER, HEADER = 0x06, 0x0F, 0x02, 0x01


def cut_points(data: bytes) -> dict[str, list[int]]:
    """Byte offsets at which to cut a log: inside the header record, inside chunks
    (start, middle, just before the end), and inside the summary."""
    recs = record_offsets(data)
    header = next(r for r in recs if r[1] == HEADER)
    chunks = [r for r in recs if r[1] == CHUNK]
    data_end = next(r for r in recs if r[1] == DATA_END)
    summary_start = data_end[0] + 9 + data_end[2]
    out = {"magic": [1, 4, 7], "header": [8, 12, header[0] + 9 + header[2] // 2]}
    out["chunk"] = sorted({o + d for o, _, n in (chunks[0], chunks[len(chunks) // 2], chunks[-1])
                           for d in (5, 9 + 20, 9 + n // 2, 9 + n - 1)})
    out["summary"] = sorted({summary_start + 3, (summary_start + len(data)) // 2,
                             len(data) - 9, len(data) - 1})
    return out
