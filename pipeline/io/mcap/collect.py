"""The messages of an MCAP log, collected per topic in one pass over its records.

Messages are decoded with the schema found in the file, through the ``mcap``
library's decoder factories: ``json`` (schema encoding ``jsonschema``) by a
small factory returning ``json.loads``, ``protobuf`` by
``mcap_protobuf.decoder.DecoderFactory`` from the file's ``FileDescriptorSet``
(the contract's own schemas by the batched numpy decoder,
:mod:`pipeline.io.mcap.fast_protobuf`). Topics an input mapping names go to
:mod:`pipeline.io.mcap.mapped`. Messages stream through: per channel only
compact arrays are kept, for :mod:`pipeline.io.mcap.reader` to assemble.
"""

from __future__ import annotations

import itertools
import json
from array import array
from collections.abc import Callable
from typing import Any

import numpy as np
from google.protobuf.message import DecodeError
from mcap.decoder import DecoderFactory
from mcap.records import Channel as McapChannel
from mcap.records import Message, Metadata, Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from ...recording import ACCEL_TOPICS, AMPLITUDE_TOPIC, PASS_TOPIC, PHASE_TOPIC, SPEED_TOPIC
from ..assemble import BlockLog
from ..gnss import GNSS_TOPIC, LOCATION_FIX, GnssCollector
from .fast_protobuf_factory import BatchCollector, FastProtobufDecoderFactory
from .mapped import Mapped, find_decoder
from .scan import PARSE_ERRORS, ScanState, scan_records, summary_definitions
from .schemas import ACCEL_BLOCK, AMPLITUDE_SETTING, PASS_EVENT, PHASE_PULSE, SPEED_SAMPLE

EXPECTED_SCHEMA = {**dict.fromkeys(ACCEL_TOPICS, ACCEL_BLOCK), SPEED_TOPIC: SPEED_SAMPLE,
                   PASS_TOPIC: PASS_EVENT, PHASE_TOPIC: PHASE_PULSE,
                   AMPLITUDE_TOPIC: AMPLITUDE_SETTING, GNSS_TOPIC: LOCATION_FIX}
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


class Collector:
    """Decoded messages accumulated per topic, compactly."""

    def __init__(self) -> None:
        self.blocks = {topic: BlockLog() for topic in ACCEL_TOPICS}
        self.speed_t_ns = array("q")
        self.speed_rpm = array("d")
        self.passes: list[tuple[int, int, str]] = []
        self.phase_t_ns = array("q")
        self.phase_seen = False  # a /vibrator/phase channel (or mapped topic) exists
        self.amplitude_t_ns = array("q")
        self.amplitude_m0r_kgm = array("d")  # NaN where the message had no value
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
        elif topic == AMPLITUDE_TOPIC:
            t_ns = int(_field(obj, "t_ns"))
            m0r = _field(obj, "m0r_kgm")
            self.amplitude_t_ns.append(t_ns)
            self.amplitude_m0r_kgm.append(np.nan if m0r is None else float(m0r))
        elif topic == GNSS_TOPIC:
            self.gnss.add(obj)


class _Scan:
    """One pass over an MCAP file's records: what its schema, channel and
    metadata records define, and the messages that could not be used."""

    def __init__(self, state: ScanState, mapped: Mapped) -> None:
        self.state = state
        self.mapped = mapped
        self.col = Collector()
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
        renamed = mapped.contract_topic(rec.topic)
        if mapped.takes(rec.topic):
            self.chans[rec.id] = (rec.topic, mapped.decoder(rec, self.schemas, unusable))
        elif renamed is not None:  # the contract's own message on another topic
            self.col.phase_seen |= renamed == PHASE_TOPIC
            decode = find_decoder(rec, self.schemas, self.factories, unusable,
                                  EXPECTED_SCHEMA[renamed])
            # without a decoder its messages are counted under the topic of the file
            self.chans[rec.id] = (renamed if decode is not None else rec.topic, decode)
            if isinstance(unusable.get(rec.topic), str):
                unusable[rec.topic] += ("; a topic mapped without a field must carry the "
                                        "contract's message (give a field for per-sample ones)")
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
        """What the reader reports of the scan: undecodable messages, unusable
        channels, the file's layout and its topics."""
        state = self.state
        layout = [f"message encoding {', '.join(sorted(self.encodings)) or 'none'}",
                  (f"{state.chunks} chunk(s), compression {', '.join(sorted(state.compressions))}"
                   if state.chunks else "unchunked"),
                  "footer present" if state.footer else "no footer"]
        return {"bad": self.bad, "unusable": self.unusable, "skipped": self.skipped,
                "layout": layout, "topics": self.topics}


def collect(fh, state: ScanState, mapped: Mapped) -> tuple[Collector, dict]:
    """Every record of the file ``fh``, the summary's definitions first: the messages
    collected per topic, and what :meth:`_Scan.info` reports of the scan."""
    scan = _Scan(state, mapped)
    chans, skipped, slow = scan.chans, scan.skipped, scan.slow
    batch = BatchCollector(scan.col, slow, SPEED_TOPIC, PHASE_TOPIC, AMPLITUDE_TOPIC)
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
