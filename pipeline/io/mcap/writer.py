"""Write a :class:`~pipeline.recording.Recording` as a contract MCAP log.

Topics ``/drum/accel``, ``/frame/front/accel``, ``/frame/rear/accel``
(``roller.AccelBlock``), ``/vibrator/speed`` (``roller.SpeedSample``),
optionally ``/pass/event`` (``roller.PassEvent``), ``/vibrator/phase``
(``roller.PhasePulse``, when the recording has phase pulses),
``/vibrator/amplitude`` (``roller.AmplitudeSetting``, when it has the amplitude
setting) and ``/gnss/fix``
(Foxglove's ``foxglove.LocationFix``, when it has GNSS fixes), plus the
``roller`` metadata record, through the official ``mcap`` writer. The output is
deterministic: the same recording and options give the same bytes.
"""

from __future__ import annotations

import heapq
import json
import os
from collections.abc import Iterator

import numpy as np
from mcap.writer import CompressionType, IndexType, Writer

from ... import __version__
from ...recording import (
    ACCEL_TOPICS,
    AMPLITUDE_TOPIC,
    FLAG_DROPPED,
    FLAG_NAN,
    FLAG_TRUNCATED,
    PASS_TOPIC,
    PHASE_TOPIC,
    SPEED_TOPIC,
    Recording,
)
from ..atomic import atomic_open
from ..gnss import GNSS_TOPIC, fix_json, fix_protobuf
from . import gnss_schema, schemas

ENCODINGS = ("json", "protobuf")
COMPRESSIONS = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                "none": CompressionType.NONE}
DEFAULT_CHUNK_SIZE = 256 * 1024  # bytes; small chunks lose less when a file is cut
LIBRARY = f"roller-pipeline/{__version__}"
METADATA_NAME = "roller"

# Sample flags that mean "this sample was never logged": its whole block is left out.
_NOT_LOGGED = FLAG_DROPPED | FLAG_TRUNCATED


def _ns(t0_ns: int, t_s: float) -> int:
    """Epoch nanoseconds of ``t_s`` seconds after ``t0_ns``."""
    return int(t0_ns) + round(float(t_s) * 1e9)


class _Encoder:
    """Payload bytes of each message type in one encoding."""

    def __init__(self, encoding: str):
        self.json = encoding == "json"
        if not self.json:
            self._accel = schemas.message_class(schemas.ACCEL_BLOCK)
            self._speed = schemas.message_class(schemas.SPEED_SAMPLE)
            self._pass = schemas.message_class(schemas.PASS_EVENT)
            self._phase = schemas.message_class(schemas.PHASE_PULSE)
            self._amplitude = schemas.message_class(schemas.AMPLITUDE_SETTING)

    def accel(self, t0_ns: int, rate_hz: float, samples: np.ndarray, seq: int,
              sensor: str) -> bytes:
        if self.json:
            text = samples.astype(str)
            text[~np.isfinite(samples)] = "null"  # JSON has no NaN: null marks invalid
            tail = f',"sensor":{_json_str(sensor)}' if sensor else ""
            return (f'{{"t0_ns":{t0_ns},"rate_hz":{float(rate_hz)!r},'
                    f'"samples":[{",".join(text.tolist())}],"seq":{seq}{tail}}}').encode()
        msg = self._accel(t0_ns=t0_ns, rate_hz=rate_hz, seq=seq, sensor=sensor)
        msg.samples.extend(samples.tolist())
        return msg.SerializeToString(deterministic=True)

    def speed(self, t_ns: int, rpm: float) -> bytes:
        if self.json:
            rpm_text = repr(float(rpm)) if np.isfinite(rpm) else "null"
            return f'{{"t_ns":{t_ns},"rpm":{rpm_text}}}'.encode()
        return self._speed(t_ns=t_ns, rpm=rpm).SerializeToString(deterministic=True)

    def pass_event(self, t_ns: int, pass_no: int, event: str) -> bytes:
        if self.json:
            return f'{{"t_ns":{t_ns},"pass":{int(pass_no)},"event":{_json_str(event)}}}'.encode()
        msg = self._pass(**{"t_ns": t_ns, "pass": int(pass_no), "event": event})
        return msg.SerializeToString(deterministic=True)

    def phase_pulse(self, t_ns: int) -> bytes:
        if self.json:
            return f'{{"t_ns":{t_ns}}}'.encode()
        return self._phase(t_ns=t_ns).SerializeToString(deterministic=True)

    def amplitude(self, t_ns: int, m0r_kgm: float) -> bytes:
        if self.json:
            text = repr(float(m0r_kgm)) if np.isfinite(m0r_kgm) else "null"
            return f'{{"t_ns":{t_ns},"m0r_kgm":{text}}}'.encode()
        return self._amplitude(t_ns=t_ns, m0r_kgm=m0r_kgm).SerializeToString(deterministic=True)


def _json_str(s: str) -> str:
    return json.dumps(s)


def _accel_messages(rec: Recording, name: str, rank: int, enc: _Encoder,
                    block_samples: int) -> Iterator[tuple[int, int, int, bytes]]:
    """(log_time, rank, seq, payload) of one accelerometer channel, in time order."""
    ch = rec.channels[name]
    rate = float(ch.rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise ValueError(f"{rec.source}: {name}: sample rate {rate!r} Hz is not positive")
    values = np.asarray(ch.values, dtype=np.float32)
    flags = np.asarray(ch.flags)
    n = values.size
    for seq, i0 in enumerate(range(0, n, block_samples)):
        i1 = min(n, i0 + block_samples)
        f = flags[i0:i1]
        if np.any(f & _NOT_LOGGED):
            continue  # a dropped block: leaves a gap in seq
        block = values[i0:i1].copy()
        block[(f & FLAG_NAN) != 0] = np.nan
        t0_ns = _ns(rec.t0_ns, ch.t0_s + i0 / rate)
        # The logger writes a block once it is full: log_time is the block's end.
        log_time = max(0, _ns(rec.t0_ns, ch.t0_s + i1 / rate))
        yield log_time, rank, seq, enc.accel(t0_ns, rate, block, seq, ch.sensor)


def _speed_messages(rec: Recording, rank: int,
                    enc: _Encoder) -> Iterator[tuple[int, int, int, bytes]]:
    sp = rec.speed
    if sp is None:
        return
    order = np.argsort(sp.t_s, kind="stable")
    for i in order:
        t_ns = _ns(rec.t0_ns, sp.t_s[i])
        yield max(0, t_ns), rank, int(i), enc.speed(t_ns, float(sp.rpm[i]))


def _pass_messages(rec: Recording, rank: int,
                   enc: _Encoder) -> Iterator[tuple[int, int, int, bytes]]:
    markers = sorted(rec.pass_markers, key=lambda m: (m.t_s, m.pass_no, m.event != "end"))
    for i, m in enumerate(markers):
        t_ns = _ns(rec.t0_ns, m.t_s)
        yield max(0, t_ns), rank, i, enc.pass_event(t_ns, m.pass_no, m.event)


def _phase_messages(rec: Recording, rank: int,
                    enc: _Encoder) -> Iterator[tuple[int, int, int, bytes]]:
    """One message per pulse, in the recording's order (a logger writes each as
    it comes, so an out-of-order pulse stays out of order)."""
    for i, t_s in enumerate(np.asarray(rec.phase_pulse_t_s, dtype=float)):
        t_ns = _ns(rec.t0_ns, t_s)
        yield max(0, t_ns), rank, i, enc.phase_pulse(t_ns)


def _amplitude_messages(rec: Recording, rank: int,
                        enc: _Encoder) -> Iterator[tuple[int, int, int, bytes]]:
    """One message per entry of the amplitude setting, in time order."""
    a = rec.amplitude
    for i in np.argsort(a.t_s, kind="stable"):
        t_ns = _ns(rec.t0_ns, a.t_s[i])
        yield max(0, t_ns), rank, int(i), enc.amplitude(t_ns, float(a.m0r_kgm[i]))


def _gnss_messages(rec: Recording, rank: int,
                   encoding: str) -> Iterator[tuple[int, int, int, bytes]]:
    """``foxglove.LocationFix`` messages; a lost fix (no position) is not written,
    as a receiver without a fix publishes nothing."""
    g = rec.gnss
    cls = gnss_schema.message_class() if encoding == "protobuf" else None
    for i in np.argsort(g.t_s, kind="stable"):
        if not (np.isfinite(g.latitude_deg[i]) and np.isfinite(g.longitude_deg[i])):
            continue
        t_ns = _ns(rec.t0_ns, g.t_s[i])
        args = (t_ns, g.latitude_deg[i], g.longitude_deg[i], g.altitude_m[i],
                g.horizontal_std_m[i])
        yield max(0, t_ns), rank, int(i), (fix_json(*args) if cls is None
                                           else fix_protobuf(cls, *args))


def write_mcap(
    path: str | os.PathLike,
    recording: Recording,
    *,
    encoding: str = "json",
    compression: str = "zstd",
    chunked: bool = True,
    summary: bool = True,
    index: bool = True,
    pass_markers: bool = True,
    block_samples: int = 100,
    chunk_size: int = DEFAULT_CHUNK_SIZE,
    metadata: bool = True,
) -> None:
    """Write ``recording`` as a contract MCAP log, atomically.

    Parameters
    ----------
    path : path-like
        Destination ``.mcap`` file; its folder must exist.
    recording : Recording
        Channels by contract name (``drum_accel``, ``frame_front_accel``,
        ``frame_rear_accel``; any subset), the speed pickup, pass markers and
        the machine. Times count from ``recording.t0_ns`` (ns since the epoch).
    encoding : {"json", "protobuf"}
        Message encoding; schema encoding ``jsonschema`` or ``protobuf``
        (a ``FileDescriptorSet`` built in code).
    compression : {"zstd", "lz4", "none"}
        Chunk compression (ignored when ``chunked`` is false).
    chunked : bool
        Group messages in chunks.
    summary : bool
        Write the summary section (repeated schemas and channels, statistics,
        summary offsets).
    index : bool
        Write message and chunk indexes (only meaningful with ``summary``).
    pass_markers : bool
        Write ``recording.pass_markers`` on ``/pass/event``.
    block_samples : int
        Samples per ``AccelBlock``. A block holding any sample flagged
        ``FLAG_DROPPED`` (or ``FLAG_TRUNCATED``) is left out whole, leaving a
        gap in ``seq``; samples flagged ``FLAG_NAN`` are written as NaN
        (protobuf) or ``null`` (JSON).
    chunk_size : int
        Target uncompressed chunk size (bytes).
    metadata : bool
        Write the ``roller`` metadata record from ``recording.machine``
        (skipped when the recording has no machine).

    The recording's ``phase_pulse_t_s``, when not None, goes on
    ``/vibrator/phase``, one ``roller.PhasePulse`` per pulse; its
    ``amplitude``, when not None, on ``/vibrator/amplitude``, one
    ``roller.AmplitudeSetting`` per entry.

    Notes
    -----
    Payload times: ``t0_ns = recording.t0_ns + round(t_s * 1e9)``. A block's
    ``log_time`` is the end of the block (when a logger would have it full), so
    it trails the payload time by one block, as the contract allows; messages
    are written in ``log_time`` order.
    """
    if encoding not in ENCODINGS:
        raise ValueError(f"encoding {encoding!r}: expected one of {ENCODINGS}")
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression {compression!r}: expected one of {tuple(COMPRESSIONS)}")
    if int(block_samples) < 1:
        raise ValueError(f"block_samples {block_samples!r} must be >= 1")
    enc = _Encoder(encoding)
    pulses = recording.phase_pulse_t_s is not None
    amplitude = recording.amplitude is not None
    if encoding == "json":
        schema_enc, msg_enc = "jsonschema", "json"

        def schema_data(name: str) -> bytes:
            return schemas.json_schema_bytes(name)
    else:
        schema_enc, msg_enc = "protobuf", "protobuf"

        def schema_data(name: str) -> bytes:
            return schemas.file_descriptor_set_bytes(phase_pulse=pulses, amplitude=amplitude)

    with atomic_open(path, "wb") as fh:
        writer = Writer(
            fh,
            chunk_size=int(chunk_size),
            compression=COMPRESSIONS[compression],
            index_types=IndexType.ALL if (summary and index) else IndexType.NONE,
            repeat_channels=summary,
            repeat_schemas=summary,
            use_chunking=chunked,
            use_statistics=summary,
            use_summary_offsets=summary,
        )
        writer.start(profile="", library=LIBRARY)
        if metadata and recording.machine is not None:
            # Written first so that a log cut short still names its machine.
            writer.add_metadata(METADATA_NAME, dict(recording.machine.to_mapping()))
        channel_ids, streams = _register(writer, recording, enc, encoding, schema_enc, msg_enc,
                                         schema_data, pass_markers, int(block_samples))
        for log_time, r, seq, payload in heapq.merge(*streams):
            writer.add_message(channel_ids[r], log_time=log_time, data=payload,
                               publish_time=log_time, sequence=seq & 0xFFFFFFFF)
        writer.finish()


def _register(writer, recording: Recording, enc, encoding: str, schema_enc: str, msg_enc: str,
              schema_data, pass_markers: bool, block_samples: int):
    """Register the schemas and one channel per topic the recording fills; the
    channel ids by stream rank and each topic's message stream (``(log_time,
    rank, seq, payload)`` in time order; the rank keeps the topics' order
    among equal times)."""
    pulses = recording.phase_pulse_t_s is not None
    amplitude = recording.amplitude is not None
    names = (schemas.SCHEMA_NAMES + ((schemas.PHASE_PULSE,) if pulses else ())
             + ((schemas.AMPLITUDE_SETTING,) if amplitude else ()))
    schema_ids = {name: writer.register_schema(name, schema_enc, schema_data(name))
                  for name in names}
    streams = []
    rank = 0
    channel_ids: dict[int, int] = {}
    for topic, name in ACCEL_TOPICS.items():
        if name in recording.channels:
            channel_ids[rank] = writer.register_channel(
                topic, msg_enc, schema_ids[schemas.ACCEL_BLOCK])
            streams.append(_accel_messages(recording, name, rank, enc, block_samples))
        rank += 1
    if recording.speed is not None:
        channel_ids[rank] = writer.register_channel(
            SPEED_TOPIC, msg_enc, schema_ids[schemas.SPEED_SAMPLE])
        streams.append(_speed_messages(recording, rank, enc))
    rank += 1
    if pass_markers and recording.pass_markers:
        channel_ids[rank] = writer.register_channel(
            PASS_TOPIC, msg_enc, schema_ids[schemas.PASS_EVENT])
        streams.append(_pass_messages(recording, rank, enc))
    rank += 1
    if pulses:
        channel_ids[rank] = writer.register_channel(
            PHASE_TOPIC, msg_enc, schema_ids[schemas.PHASE_PULSE])
        streams.append(_phase_messages(recording, rank, enc))
    rank += 1
    if amplitude:
        channel_ids[rank] = writer.register_channel(
            AMPLITUDE_TOPIC, msg_enc, schema_ids[schemas.AMPLITUDE_SETTING])
        streams.append(_amplitude_messages(recording, rank, enc))
    rank += 1
    if recording.gnss is not None:
        fix_schema = writer.register_schema(
            gnss_schema.LOCATION_FIX, schema_enc,
            gnss_schema.json_schema_bytes() if encoding == "json"
            else gnss_schema.file_descriptor_set_bytes())
        channel_ids[rank] = writer.register_channel(GNSS_TOPIC, msg_enc, fix_schema)
        streams.append(_gnss_messages(recording, rank, encoding))
    return channel_ids, streams
