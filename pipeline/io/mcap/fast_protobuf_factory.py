"""The fast protobuf decoder's place in the MCAP reader: the check that a
schema is exactly the contract's, the decoder factory put before
``mcap_protobuf``'s, and the collector that holds the fast topics' messages
and decodes them in batches (:mod:`.fast_protobuf` reads the wire format)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from google.protobuf import descriptor_pb2
from mcap.decoder import DecoderFactory
from mcap.records import Schema
from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

from .fast_protobuf import BATCH, SPECS, Batch, NeedsGeneric, decode_batch, decode_one
from .schemas import (
    ACCEL_BLOCK,
    AMPLITUDE_SETTING,
    PHASE_PULSE,
    SPEED_SAMPLE,
    file_descriptor_proto,
)


# -- the schema check ------------------------------------------------------------
def _field_key(f: descriptor_pb2.FieldDescriptorProto) -> tuple:
    """What of a field decides how its bytes decode and what its absence reads as."""
    return (f.name, f.number, f.type, f.label, f.type_name, f.extendee,
            f.HasField("default_value"), f.HasField("oneof_index"), f.proto3_optional)


def _message_key(msg: descriptor_pb2.DescriptorProto) -> tuple:
    return (tuple(sorted(_field_key(f) for f in msg.field)), len(msg.nested_type),
            len(msg.enum_type), len(msg.extension), len(msg.extension_range),
            len(msg.oneof_decl))


def schema_is_contract(schema_data: bytes, name: str) -> bool:
    """True when the ``FileDescriptorSet`` defines message ``name`` exactly as the contract.

    The message must be defined once, in a proto3 file, with the contract's
    fields (names, numbers, types, labels) and nothing more.
    """
    if name not in SPECS:
        return False
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema_data)
    found = [(fd.syntax, msg) for fd in fds.file for msg in fd.message_type
             if f"{fd.package}.{msg.name}" == name]
    if len(found) != 1 or found[0][0] != "proto3":
        return False
    fdp = file_descriptor_proto()
    contract = next(m for m in fdp.message_type if f"{fdp.package}.{m.name}" == name)
    return _message_key(found[0][1]) == _message_key(contract)


def fast_decoder(name: str, generic: Callable[[bytes], Any]) -> Callable[[bytes], Any]:
    """A per-message decoder (dicts), ``generic`` reading what it cannot.

    It carries ``fast_schema`` (the message name) and ``generic`` (the
    fallback), which :class:`BatchCollector` uses to decode in batches.
    """

    def decode(data: bytes) -> Any:
        try:
            return decode_one(data, name)
        except NeedsGeneric:
            return generic(data)

    decode.fast_schema = name  # type: ignore[attr-defined]
    decode.generic = generic  # type: ignore[attr-defined]
    return decode


class FastProtobufDecoderFactory(DecoderFactory):
    """Fast decoders for the messages of :data:`SPECS`; None otherwise.

    Put it before the generic ``mcap_protobuf`` factory: for any other schema,
    or one not exactly the contract's, it returns None and the generic factory
    is asked next.
    """

    def __init__(self) -> None:
        self._generic = ProtobufDecoderFactory()

    def decoder_for(self, message_encoding: str,
                    schema: Schema | None) -> Callable[[bytes], Any] | None:
        if (message_encoding != "protobuf" or schema is None
                or schema.encoding != "protobuf" or schema.name not in SPECS):
            return None
        try:
            if not schema_is_contract(schema.data, schema.name):
                return None
            generic = self._generic.decoder_for(message_encoding, schema)
        except Exception:  # noqa: BLE001 - any schema trouble: the generic factory reports it
            return None
        if generic is None:
            return None
        return fast_decoder(schema.name, generic)


# -- batching inside the MCAP reader's collection ---------------------------------
class BatchCollector:
    """Holds the fast topics' messages and decodes them in batches into a collector.

    Parameters
    ----------
    col : object
        The reader's collector: ``blocks`` (topic -> ``BlockLog``),
        ``speed_t_ns`` (``array('q')``) and ``speed_rpm`` (``array('d')``).
    slow : callable
        ``slow(topic, decode, message)`` handles one message the generic way
        (decode, add, count failures); a batch the fast path cannot read goes
        through it message by message, in order.
    speed_topic : str
    phase_topic : str, optional
        The phase pulse's topic; its ``t_ns`` go to ``col.phase_t_ns``.
    amplitude_topic : str, optional
        The amplitude setting's topic; its ``t_ns`` and ``m0r_kgm`` go to
        ``col.amplitude_t_ns`` and ``col.amplitude_m0r_kgm``.
    batch : int
        Messages per topic decoded together.
    """

    def __init__(self, col: Any, slow: Callable[[str, Callable, Any], None],
                 speed_topic: str, phase_topic: str | None = None,
                 amplitude_topic: str | None = None, batch: int = BATCH) -> None:
        self.col = col
        self.slow = slow
        self.speed_topic = speed_topic
        self.phase_topic = phase_topic
        self.amplitude_topic = amplitude_topic
        self.batch = batch
        self.pending: dict[str, tuple[Callable, list]] = {}

    def offer(self, topic: str, decode: Callable, message: Any) -> bool:
        """Take ``message`` for batching (True), or leave it to the caller (False)."""
        entry = self.pending.get(topic)
        if entry is not None and entry[0] is decode:  # the common case, kept cheap
            held = entry[1]
            held.append(message)
            if len(held) >= self.batch:
                self.flush(topic)
            return True
        if entry is not None:
            self.flush(topic)  # another decoder on this topic: keep the file order
        name = getattr(decode, "fast_schema", None)
        if name is None or not (topic in self.col.blocks and name == ACCEL_BLOCK
                                or topic == self.speed_topic and name == SPEED_SAMPLE
                                or topic == self.phase_topic and name == PHASE_PULSE
                                or topic == self.amplitude_topic and name == AMPLITUDE_SETTING):
            return False
        self.pending[topic] = (decode, [message])
        if self.batch <= 1:
            self.flush(topic)
        return True

    def flush(self, topic: str | None = None) -> None:
        """Decode the held messages of ``topic`` (all topics when None)."""
        for t in ([topic] if topic is not None else list(self.pending)):
            decode, messages = self.pending.pop(t, (None, []))
            if not messages:
                continue
            name = decode.fast_schema
            try:
                b = decode_batch([m.data for m in messages], name)
            except NeedsGeneric:
                for m in messages:
                    self.slow(t, decode.generic, m)
                continue
            if name == ACCEL_BLOCK:
                _append_blocks(self.col.blocks[t], b,
                               [getattr(m, "channel_id", 0) for m in messages])
            elif name == PHASE_PULSE:
                self.col.phase_t_ns.frombytes(b.fields["t_ns"].tobytes())
            elif name == AMPLITUDE_SETTING:
                self.col.amplitude_t_ns.frombytes(b.fields["t_ns"].tobytes())
                self.col.amplitude_m0r_kgm.frombytes(b.fields["m0r_kgm"].tobytes())
            else:
                self.col.speed_t_ns.frombytes(b.fields["t_ns"].tobytes())
                self.col.speed_rpm.frombytes(b.fields["rpm"].tobytes())


def _append_blocks(log: Any, b: Batch, sources: list[int]) -> None:
    """Add decoded blocks to a ``BlockLog`` as its ``add`` would, one by one
    (``sources``: each message's MCAP channel id)."""
    sensor = next((s for s in b.strings if s), "") if b.strings else ""
    log.add_many(b.fields["t0_ns"], b.fields["rate_hz"], b.fields["seq"], b.sizes, b.samples,
                 sensor, np.asarray(sources, dtype=np.int64))
