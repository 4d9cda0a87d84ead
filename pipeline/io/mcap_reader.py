"""Read a contract MCAP log into a :class:`~pipeline.recording.Recording`.

Messages are decoded with the schema found in the file, through the ``mcap``
library's decoder factories: ``json`` (schema encoding ``jsonschema``) by a
small factory returning ``json.loads``, ``protobuf`` by
``mcap_protobuf.decoder.DecoderFactory`` from the file's ``FileDescriptorSet``.
No compiled-in message class is used, so both encodings read through one path.

Topics an input mapping names (per-sample messages such as ROS 2
``sensor_msgs/msg/Imu`` in CDR, or a vendor's JSON) are read through
:mod:`pipeline.io.mcap_mapped`; a file with no usable data is refused naming
its topics with their schemas and encodings (:mod:`pipeline.io.refusals`).

Records come from :mod:`pipeline.io.mcap_scan`, which survives files cut
short and damaged chunks; blocks become uniform channels in
:mod:`pipeline.io.assemble`. Messages stream through: per channel only compact
arrays are kept.
"""

from __future__ import annotations

import itertools
import json
import os
from array import array
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from google.protobuf.message import DecodeError
from mcap.decoder import DecoderFactory
from mcap.records import Channel as McapChannel
from mcap.records import Message, Metadata, Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from ..errors import InputError
from ..model.machine import MachineError
from ..recording import (
    ACCEL_TOPICS,
    PASS_TOPIC,
    PHASE_TOPIC,
    SPEED_TOPIC,
    Recording,
)
from .assemble import BlockLog
from .fast_protobuf import BatchCollector, FastProtobufDecoderFactory
from .gnss import GNSS_TOPIC, LOCATION_FIX, GnssCollector, mcap_series
from .input_map import InputMap
from .limits import mask_absurd
from .machine_file import METADATA_SOURCE, resolve_machine, unknown_metadata_keys
from .mcap_channels import (
    accel_channels,
    correct_clock,
    drop_stray_speed,
    markers,
    missing,
    pad_truncated,
    phase_pulses,
    speed_series,
)
from .mcap_mapped import Mapped, find_decoder
from .mcap_scan import MAGIC, PARSE_ERRORS, ScanState, scan_records, summary_definitions
from .refusals import mcap_refusal
from .regular import open_regular, sha256_of
from .schemas import ACCEL_BLOCK, PASS_EVENT, PHASE_PULSE, SPEED_SAMPLE

NAME = "mcap"
SUFFIXES = (".mcap",)
EXPECTED_SCHEMA = {**dict.fromkeys(ACCEL_TOPICS, ACCEL_BLOCK), SPEED_TOPIC: SPEED_SAMPLE,
                   PASS_TOPIC: PASS_EVENT, PHASE_TOPIC: PHASE_PULSE,
                   GNSS_TOPIC: LOCATION_FIX}
METADATA_NAME = "roller"
# What decoding and field extraction of one damaged message can raise.
_DECODE_ERRORS = PARSE_ERRORS + (DecodeError, TypeError, AttributeError, KeyError)


class JsonDecoderFactory(DecoderFactory):
    """Decodes ``json`` messages (schema ``jsonschema`` or none) to Python objects."""

    def decoder_for(self, message_encoding: str,
                    schema: Schema | None) -> Callable[[bytes], Any] | None:
        if message_encoding != "json":
            return None
        if schema is not None and schema.encoding not in ("jsonschema", ""):
            return None
        return json.loads


def decoder_factories() -> list[DecoderFactory]:
    return [JsonDecoderFactory(), ProtobufDecoderFactory()]


def detect(path: str | os.PathLike) -> bool:
    """True when the file starts with the MCAP magic bytes."""
    try:
        with open(path, "rb") as fh:
            return fh.read(len(MAGIC)) == MAGIC
    except OSError:
        return False


def _field(obj: Any, name: str) -> Any:
    if isinstance(obj, dict):
        return obj.get(name)
    return getattr(obj, name, None)


def _samples(raw: Any) -> np.ndarray:
    if raw is None or isinstance(raw, dict | str | bytes):
        raise ValueError("samples is not a list of numbers")
    # None (JSON null) and "NaN" become NaN in a float64 conversion; a signalling
    # NaN "fails" the float32 cast by design and comes back quiet; a value beyond
    # float32 (1e308) becomes infinite, an absurd value masked as one.
    with np.errstate(invalid="ignore", over="ignore"):
        return np.asarray(raw, dtype=np.float64).astype(np.float32).ravel()


def _number(raw: Any, name: str) -> float:
    if raw is None:
        raise ValueError(f"no {name} field")
    return float(raw)


class _Collector:
    """Decoded messages accumulated per topic, compactly."""

    def __init__(self) -> None:
        self.blocks = {topic: BlockLog() for topic in ACCEL_TOPICS}
        self.speed_t_ns = array("q")
        self.speed_rpm = array("d")
        self.passes: list[tuple[int, int, str]] = []
        self.phase_t_ns = array("q")
        self.phase_seen = False  # a /vibrator/phase channel (or mapped topic) exists
        self.gnss = GnssCollector()
        self.metadata: dict[str, str] | None = None
        #: (byte offset, log time of the last message before) of a differing copy
        self.metadata_conflict: tuple[int, int | None] | None = None

    def add(self, topic: str, obj: Any, channel_id: int = 0) -> None:
        if topic in self.blocks:
            self.blocks[topic].add(int(_field(obj, "t0_ns")), _number(_field(obj, "rate_hz"),
                                   "rate_hz"), int(_field(obj, "seq") or 0),
                                   _samples(_field(obj, "samples")),
                                   str(_field(obj, "sensor") or ""), channel_id)
        elif topic == SPEED_TOPIC:
            t_ns = int(_field(obj, "t_ns"))
            rpm = _field(obj, "rpm")
            self.speed_t_ns.append(t_ns)
            self.speed_rpm.append(np.nan if rpm is None else float(rpm))
        elif topic == PASS_TOPIC:
            self.passes.append((int(_field(obj, "t_ns")), int(_field(obj, "pass")),
                                str(_field(obj, "event") or "")))
        elif topic == PHASE_TOPIC:
            self.phase_t_ns.append(int(_field(obj, "t_ns")))
        elif topic == GNSS_TOPIC:
            self.gnss.add(obj)


def read(path: str | os.PathLike, machine_file: str | os.PathLike | None = None,
         input_map: InputMap | None = None) -> Recording:
    """Read one MCAP log: the contract's topics, and those an input mapping names.

    Parameters
    ----------
    path : path-like
        The ``.mcap`` file: chunked or not, chunks uncompressed, lz4 or zstd,
        with or without summary and index, possibly cut short or damaged.
    machine_file : path-like, optional
        ``--machine FILE``; wins over ``<stem>.machine.toml`` beside the log,
        which wins over the ``roller`` metadata record.
    input_map : InputMap, optional
        Topics of per-sample messages (ROS 2 ``sensor_msgs/msg/Imu``, a
        vendor's JSON) for contract channels (:mod:`pipeline.io.input_map`).

    Returns
    -------
    Recording
        Time zero ``t0_ns`` is the earliest sample of any channel. Problems with
        the data are in ``recording.warnings``; ``complete_until_s`` is set when
        the file was cut short.

    Raises
    ------
    InputError
        Not an MCAP file, unreadable, no contract data at all, or no usable
        machine parameters.
    """
    p = Path(path)
    source = p.name
    try:
        with open_regular(p) as fh:
            size = os.fstat(fh.fileno()).st_size
            sha = sha256_of(fh, size)
            fh.seek(0)
            if fh.read(len(MAGIC)) != MAGIC:
                raise InputError(source, "not an MCAP file (no MCAP magic bytes at the start)")
            state = ScanState(size=size, issues=[])
            mapped = Mapped(input_map, JsonDecoderFactory())
            col, info = _collect(fh, state, mapped)
        grown = p.stat().st_size - size
    except OSError as err:
        raise InputError(source, f"cannot read file: {err.strerror or err}") from None
    rec = _recording(p, sha, size, col, state, info, mapped)
    if grown > 0:
        rec.warn(f"the file grew by {grown} bytes while it was read (still being written?): "
                 f"its first {size} bytes are analyzed", None, rec.t_end_s)
    _machine(rec, p, machine_file, col.metadata)
    mask_absurd(rec)
    return rec


def _recording(p: Path, sha: str, size: int, col: _Collector, state: ScanState,
               info: dict, mapped: Mapped) -> Recording:
    """The Recording (without machine) from what was collected."""
    pending: list[tuple[str | None, str, int | None]] = []  # warnings before t0 is known
    # the mapped per-sample channels join the contract's before any is re-timed
    built = accel_channels(col, pending,
                           lambda b: mapped.build(col, b, pending, info["topics"]))
    correct_clock(col, built, pending)
    spans = [(a.origin_ns, a.end_ns) for a in built.values() if a is not None]
    drop_stray_speed(col, spans, pending)
    t_first = [a for a, _ in spans]
    if len(col.speed_t_ns):
        t_first.append(min(col.speed_t_ns))
    if not t_first:
        raise InputError(p.name, _refusal(state, info, mapped))
    t0_ns = int(min(t_first))
    rec = Recording(source=p.name, path=str(p), sha256=sha, format=NAME, t0_ns=t0_ns,
                    machine=None, machine_source="", channels={}, speed=None)
    rec.record(f"read {p.name} ({size} bytes) with pipeline.io.mcap_reader: "
               + ", ".join(info["layout"]))
    if mapped.map is not None:
        rec.record(mapped.describe())

    def rel(t_ns: int | None) -> float | None:
        return None if t_ns is None else (int(t_ns) - t0_ns) / 1e9

    _report_scan(rec, state, info, rel)
    for name, msg, t_ns in pending:
        rec.warn(msg, name, rel(t_ns))
    for topic, name in ACCEL_TOPICS.items():
        if name not in built:
            missing(rec, mapped.topic_of(name, topic))
        elif built[name] is not None:
            rec.channels[name] = built[name].channel(t0_ns)
            if built[name].sensor:
                rec.sensors[name] = built[name].sensor
    rec.speed = speed_series(col, t0_ns, rec)
    rec.pass_markers = markers(col, t0_ns, rec)
    rec.phase_pulse_t_s = phase_pulses(col, t0_ns, rec, mapped.topic_of("phase_pulse",
                                                                        PHASE_TOPIC))
    rec.gnss = mcap_series(col.gnss, t0_ns, rec)
    _cut(rec, state, size)
    if col.metadata_conflict is not None:
        offset, t_ns = col.metadata_conflict
        rec.warn("several differing 'roller' metadata records; the first is used "
                 f"({_position(offset, rel(t_ns))})", None, rel(t_ns))
    rec.record("assembled " + ", ".join(f"{c.name} ({c.rate_hz:g} Hz, {len(c)} samples)"
                                        for c in rec.channels.values()))
    return rec


def _cut(rec: Recording, state: ScanState, size: int) -> None:
    """A file cut short: where its data end, the channels padded to the cut."""
    issue = next((i for i in state.issues if i.kind == "truncated"), None)
    if issue is None:
        return
    ends = [c.t_end_s for c in rec.channels.values()]
    if not ends and rec.speed is not None and rec.speed.t_s.size:
        ends = [float(rec.speed.t_s[-1])]
    rec.complete_until_s = min(ends) if ends else 0.0
    pad_truncated(rec)
    rec.warn(f"data end early, at byte {issue.offset} of {size} ({issue.message}; "
             "file cut short?): every complete message before kept; data complete until "
             f"t={rec.complete_until_s:.3f} s", None, rec.complete_until_s)


def _report_scan(rec: Recording, state: ScanState, info: dict,
                 rel: Callable[[int | None], float | None]) -> None:
    """Warnings for damaged records and chunks, undecodable messages and channels."""
    for issue in state.issues:
        if issue.kind == "corrupt_chunk":
            rec.warn(f"{issue.message}; messages logged from t={rel(issue.start_ns):.3f} s to "
                     f"t={rel(issue.end_ns):.3f} s lost (masked as dropped)", None,
                     rel(issue.start_ns))
        elif issue.kind not in ("truncated",):
            t_s = rel(issue.after_ns)
            rec.warn(f"{issue.message} ({_position(issue.offset, t_s, issue.message)})", None,
                     t_s)
    for topic, (count, t_ns, err) in info["bad"].items():
        rec.warn(f"{count} undecodable message(s) skipped: {err}", topic, rel(t_ns))
    for topic, (why, offset) in info["unusable"].items():
        count, t_ns = info["skipped"].get(topic, (0, None))
        if t_ns is None:
            rec.warn(f"channel not decodable, left out: {why} (no message of it read; t "
                     f"unknown, channel record at byte {offset})", topic)
        else:
            rec.warn(f"channel not decodable, left out: {why} ({count} message(s) skipped, "
                     "the first at this time)", topic, rel(t_ns))


def _position(offset: int, t_s: float | None, message: str = "") -> str:
    """Where a problem without a time of its own sits: its byte (unless ``message``
    names it), and the time of the last message read before it, or ``t unknown``."""
    if t_s is None:
        return f"t unknown: no message read before byte {offset}"
    at = "" if f"byte {offset}" in message else f"at byte {offset}; "
    return f"{at}the time is that of the last message read before it"


def _refusal(state: ScanState, info: dict, mapped: Mapped) -> str:
    """The refusal of a file with no usable data: its topics, schemas and encodings."""
    lost = "; ".join(i.message for i in state.issues[:3])
    expected = [*mapped.by_topic, *(t for t in EXPECTED_SCHEMA if not mapped.leaves_out(t)
                                    and t not in mapped.by_topic)]
    # each channel's topic, as the mapping names it, for the closest-match hint
    wanted = {name: mapped.topic_of(name, topic) for topic, name in ACCEL_TOPICS.items()}
    wanted["vibrator_rpm"] = mapped.topic_of("vibrator_rpm", SPEED_TOPIC)
    unusable = {t: why for t, (why, _) in info["unusable"].items()}
    return mcap_refusal(expected, info["topics"], unusable, lost, wanted)


class _Scan:
    """One pass over an MCAP file's records: what its schema, channel and
    metadata records define, and the messages that could not be used."""

    def __init__(self, state: ScanState, mapped: Mapped) -> None:
        self.state = state
        self.mapped = mapped
        self.col = _Collector()
        self.schemas: dict[int, Schema] = {}
        self.chans: dict[int, tuple[str, Callable | None]] = {}
        self.bad: dict[str, list] = {}
        self.unusable: dict[str, Any] = {}  # topic -> (why, byte offset of its channel record)
        self.skipped: dict[str, list] = {}  # topic -> [messages, first log time] of unusable channels
        self.encodings: set[str] = set()
        self.topics: dict[str, tuple[str, str]] = {}  # every topic: (schema name, message encoding)
        # The batched decoder reads the contract's own protobuf schemas with numpy;
        # any other schema, and any payload it is unsure of, takes the generic path.
        self.factories = [FastProtobufDecoderFactory(), *decoder_factories()]

    def slow(self, topic: str, decode: Callable, rec: Message) -> None:
        """One message through its generic decoder; a failure is counted per topic."""
        try:
            self.col.add(topic, decode(rec.data), rec.channel_id)
        except _DECODE_ERRORS as err:
            entry = self.bad.setdefault(topic, [0, rec.log_time, f"{type(err).__name__}: {err}"])
            entry[0] += 1

    def channel(self, rec: McapChannel) -> None:
        """A channel record: its topic's decoder, or why it has none."""
        if rec.id in self.chans:
            return  # repeated in the summary
        mapped, unusable = self.mapped, self.unusable
        schema = self.schemas.get(rec.schema_id)
        self.topics.setdefault(rec.topic, (schema.name if schema else "", rec.message_encoding))
        self.col.phase_seen |= rec.topic == PHASE_TOPIC and not mapped.leaves_out(PHASE_TOPIC)
        if mapped.takes(rec.topic):
            self.chans[rec.id] = (rec.topic, mapped.decoder(rec, self.schemas, unusable))
        elif rec.topic not in EXPECTED_SCHEMA or mapped.leaves_out(rec.topic):
            return  # a topic neither the contract nor the mapping names
        else:
            self.chans[rec.id] = (rec.topic, find_decoder(rec, self.schemas, self.factories,
                                                          unusable, EXPECTED_SCHEMA[rec.topic]))
        if isinstance(unusable.get(rec.topic), str):
            unusable[rec.topic] = (unusable[rec.topic], self.state.offset)
        self.encodings.add(rec.message_encoding)

    def metadata(self, rec: Metadata) -> None:
        """The contract's metadata record: the first kept, a different repeat noted."""
        col = self.col
        if col.metadata is None:
            col.metadata = dict(rec.metadata)
        elif dict(rec.metadata) != col.metadata and col.metadata_conflict is None:
            col.metadata_conflict = (self.state.offset, self.state.last_ns)

    def info(self) -> dict:
        """What :func:`_recording` and :func:`_report_scan` report of the scan."""
        state = self.state
        layout = [f"message encoding {', '.join(sorted(self.encodings)) or 'none'}",
                  (f"{state.chunks} chunk(s), compression {', '.join(sorted(state.compressions))}"
                   if state.chunks else "unchunked"),
                  "footer present" if state.footer else "no footer"]
        return {"bad": self.bad, "unusable": self.unusable, "skipped": self.skipped,
                "layout": layout, "topics": self.topics}


def _collect(fh, state: ScanState, mapped: Mapped) -> tuple[_Collector, dict]:
    scan = _Scan(state, mapped)
    chans, skipped, slow = scan.chans, scan.skipped, scan.slow
    batch = BatchCollector(scan.col, slow, SPEED_TOPIC, PHASE_TOPIC)
    # Definitions from the summary first: the data section's copies may be damaged.
    for rec in itertools.chain(summary_definitions(fh, state.size), scan_records(fh, state)):
        # the messages, by far the most records, are handled here, not in a call each
        if isinstance(rec, Message):
            topic, decode = chans.get(rec.channel_id, (None, None))
            if decode is None:
                if topic is not None:  # a contract topic left out: its first message's time
                    skipped.setdefault(topic, [0, rec.log_time])[0] += 1
                continue
            if mapped.takes(topic):
                mapped.add(topic, rec.data, rec.log_time, decode)
                continue
            if not batch.offer(topic, decode, rec):
                slow(topic, decode, rec)
        elif isinstance(rec, Schema):
            scan.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, McapChannel):
            scan.channel(rec)
        elif isinstance(rec, Metadata) and rec.name == METADATA_NAME:
            scan.metadata(rec)
    batch.flush()
    return scan.col, scan.info()


def _machine(rec: Recording, path: Path, machine_file, metadata: dict | None) -> None:
    try:
        rec.machine, rec.machine_source = resolve_machine(path, machine_file, metadata)
    except InputError:
        raise
    except MachineError as err:
        raise InputError(rec.source, f"machine parameters: {err}") from None
    rec.record(f"machine from {rec.machine_source}")
    if metadata and rec.machine_source == METADATA_SOURCE:
        for problem in unknown_metadata_keys(metadata):
            rec.warn(f"{problem}: ignored")
