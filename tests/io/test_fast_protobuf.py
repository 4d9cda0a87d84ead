"""The batched protobuf fast path gives exactly what the generic decoder path gives.

The reference is the library path the reader uses: ``mcap_protobuf``'s decoder
built from the file's schema, then the fields read as the reader's collector
reads them (``pipeline.io.mcap.collect.Collector.add``).
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from google.protobuf.message import DecodeError
from hypothesis import given, settings
from hypothesis import strategies as st
from mcap.records import Message, Schema

from pipeline.io.mcap import fast_protobuf as fp
from pipeline.io.mcap import fast_protobuf_factory as fpm
from pipeline.io.mcap import schemas
from pipeline.io.mcap.collect import Collector
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import ACCEL_TOPICS, SPEED_TOPIC

from .conftest import make_recording

ACCEL = schemas.ACCEL_BLOCK
SPEED = schemas.SPEED_SAMPLE
DRUM = "/drum/accel"


def _schema(name: str, data: bytes | None = None, sid: int = 1) -> Schema:
    return Schema(id=sid, name=name, encoding="protobuf",
                  data=schemas.file_descriptor_set_bytes() if data is None else data)


def _decoders(name: str):
    """(fast, generic) decoders for the contract schema, as the reader gets them."""
    from mcap_protobuf.decoder import DecoderFactory

    schema = _schema(name)
    fast = fpm.FastProtobufDecoderFactory().decoder_for("protobuf", schema)
    generic = DecoderFactory().decoder_for("protobuf", schema)
    assert fast is not None and generic is not None
    return fast, generic


# -- wire-format building blocks -----------------------------------------------------
def varint(v: int) -> bytes:
    v &= (1 << 64) - 1
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def key(field: int, wire: int) -> bytes:
    return varint(field << 3 | wire)


def f_varint(field: int, v: int) -> bytes:
    return key(field, 0) + varint(v)


def f_double(field: int, v: float) -> bytes:
    return key(field, 1) + struct.pack("<d", v)


def f_bytes(field: int, b: bytes) -> bytes:
    return key(field, 2) + varint(len(b)) + b


def packed(values: np.ndarray) -> bytes:
    return f_bytes(3, np.asarray(values, dtype="<f4").tobytes())


def unpacked(values: np.ndarray) -> bytes:
    return b"".join(key(3, 5) + np.float32(v).tobytes() for v in np.asarray(values, "<f4"))


def accel_payload(t0_ns=1_780_300_800_000_000_000, rate_hz=1000.0, samples=(), seq=7,
                  sensor="drum-1") -> bytes:
    """A payload as the generated class serializes it (proto3: defaults left out)."""
    msg = schemas.message_class(ACCEL)(t0_ns=t0_ns, rate_hz=rate_hz, seq=seq, sensor=sensor)
    msg.samples.extend(np.asarray(samples, dtype=np.float32).tolist())
    return msg.SerializeToString()


# -- the reference: what the reader's collector keeps -------------------------------
def collected(payloads: list[bytes], topic: str, decode) -> tuple:
    """BlockLog / speed arrays after the reader's per-message path, and failures."""
    col = Collector()
    failed = 0
    for p in payloads:
        try:
            col.add(topic, decode(p))
        except DecodeError:
            failed += 1
    return _state(col, topic), failed


def collected_fast(payloads: list[bytes], topic: str, fast, batch: int) -> tuple:
    """The same through :class:`BatchCollector`, its generic fallback counting failures."""
    col = Collector()
    failed = [0]

    def slow(t, decode, m):
        try:
            col.add(t, decode(m.data))
        except DecodeError:
            failed[0] += 1

    bc = fpm.BatchCollector(col, slow, SPEED_TOPIC, batch=batch)
    for i, p in enumerate(payloads):
        msg = Message(channel_id=1, sequence=i, log_time=i, publish_time=i, data=p)
        assert bc.offer(topic, fast, msg)
    bc.flush()
    return _state(col, topic), failed[0]


def _state(col: Collector, topic: str) -> tuple:
    if topic == SPEED_TOPIC:
        return (bytes(col.speed_t_ns), bytes(col.speed_rpm))
    log = col.blocks[topic]
    return (bytes(log.t0_ns), bytes(log.rate_hz), bytes(log.seq), bytes(log.start),
            bytes(log.size), log.all_samples().tobytes(), log.sensor)


def assert_same(payloads: list[bytes], name: str = ACCEL, batches=(1, 3, 4096)) -> None:
    fast, generic = _decoders(name)
    topic = DRUM if name == ACCEL else SPEED_TOPIC
    want = collected(payloads, topic, generic)
    for batch in batches:
        assert collected_fast(payloads, topic, fast, batch) == want, f"batch={batch}"
    # the per-message fast decoder as well
    assert collected(payloads, topic, fast) == want


# -- payload shapes -----------------------------------------------------------------
def test_contract_blocks_of_a_logger():
    rng = np.random.default_rng(1)
    payloads = [accel_payload(t0_ns=1_780_300_800_000_000_000 + k * 100_000_000, seq=k,
                              samples=rng.normal(0, 5, 100)) for k in range(300)]
    payloads.append(accel_payload(seq=300, samples=rng.normal(0, 5, 1)))  # a short last block
    assert_same(payloads)


def test_nan_inf_signed_zero_subnormal_and_signalling_nan():
    bits = np.array([0x7FC00000, 0xFFC00000, 0x7FA00001, 0x7F800001, 0x7F800000, 0xFF800000,
                     0x80000000, 0x00000001, 0x807FFFFF, 0x3F800000], dtype="<u4")
    vals = bits.view("<f4")
    payloads = [packed(vals), unpacked(vals), accel_payload(samples=vals),
                accel_payload(rate_hz=float("nan"), samples=vals[:3])]
    assert_same(payloads)


def test_empty_and_missing_fields_read_as_proto3_defaults():
    payloads = [b"", accel_payload(t0_ns=0, rate_hz=0.0, seq=0, sensor=""),
                f_varint(1, 123), f_double(2, 500.0), packed(np.zeros(0)),
                accel_payload(samples=np.ones(5), sensor="")]
    assert_same(payloads)
    one = fp.decode_one(b"", ACCEL)
    assert one["t0_ns"] == 0 and one["rate_hz"] == 0.0 and one["seq"] == 0
    assert one["sensor"] == "" and one["samples"].size == 0


def test_unknown_extra_fields_are_skipped():
    base = accel_payload(samples=np.arange(4.0))
    extras = [f_varint(6, 1 << 62), key(7, 1) + b"\x01" * 8, key(8, 5) + b"\x02" * 4,
              f_bytes(9, b"\xff\xfe anything"), f_varint(2**29 - 1, 5), f_bytes(100, b"")]
    payloads = [base + e for e in extras] + [e + base for e in extras]
    payloads.append(b"".join(extras) + base + b"".join(extras))
    assert_same(payloads)


def test_non_packed_mixed_and_split_samples_concatenate():
    a, b = np.array([1.5, -2.0, 3.25]), np.array([4.0, np.nan])
    payloads = [unpacked(a), packed(a) + packed(b), unpacked(a) + packed(b) + unpacked(b),
                f_varint(1, 10) + unpacked(a) + f_double(2, 1e3) + packed(b) + f_varint(4, 3)]
    assert_same(payloads)
    got = fp.decode_one(payloads[2], ACCEL)["samples"]
    assert got.tobytes() == np.concatenate([a, b, b]).astype("<f4").tobytes()


def test_any_field_order_and_last_scalar_wins():
    payloads = [f_bytes(5, b"z") + f_varint(4, 9) + packed(np.ones(2)) + f_double(2, 2e3)
                + f_varint(1, 5),
                f_varint(1, 5) + f_varint(1, 6) + f_double(2, 1.0) + f_double(2, 2.0)
                + f_varint(4, 1) + f_varint(4, 2) + f_bytes(5, b"a") + f_bytes(5, "b\u00e9".encode())]
    assert_same(payloads)
    d = fp.decode_one(payloads[1], ACCEL)
    assert (d["t0_ns"], d["rate_hz"], d["seq"], d["sensor"]) == (6, 2.0, 2, "b\u00e9")


def test_extreme_integers():
    payloads = [accel_payload(t0_ns=-1, seq=2**64 - 1), accel_payload(t0_ns=-(2**63), seq=1),
                accel_payload(t0_ns=2**63 - 1, seq=2**63),
                f_varint(1, 2**64 - 5) + f_varint(4, 2**64 - 5)]
    assert_same(payloads)
    assert fp.decode_one(payloads[0], ACCEL)["t0_ns"] == -1


def test_speed_samples():
    rng = np.random.default_rng(2)
    payloads = [schemas.message_class(SPEED)(t_ns=1_780_300_800_000_000_000 + k * 50_000_000,
                                              rpm=float(r)).SerializeToString()
                for k, r in enumerate(np.round(rng.uniform(0, 2600, 200)))]
    payloads += [b"", f_double(2, float("nan")), f_varint(1, 2**64 - 1), f_double(2, -0.0)
                 + f_varint(9, 3)]
    assert_same(payloads, SPEED)


@pytest.mark.parametrize("bad", [
    f_bytes(5, b"\xff\xfe"),  # invalid UTF-8 in a string: the generic parser rejects it
    accel_payload(samples=np.ones(3))[:-3],  # cut inside a field
    key(3, 2) + varint(6) + b"\x00" * 6,  # packed floats not a multiple of 4 bytes
    key(10, 3) + key(10, 4),  # a group
    key(1, 2) + varint(1) + b"\x05",  # a contract field with another wire type
    b"\x80" * 11,  # an endless varint
    key(0, 0) + b"\x01",  # field number 0
])
def test_what_it_is_not_sure_of_goes_to_the_generic_decoder(bad):
    good = [accel_payload(seq=k, samples=np.ones(4) * k) for k in range(6)]
    with pytest.raises(fp.NeedsGeneric):
        fp.decode_batch([bad], ACCEL)
    # the whole batch then reads the generic way: same blocks, same failures
    assert_same(good[:3] + [bad] + good[3:], batches=(1, 2, 4096))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(
    st.integers(-(2**63), 2**63 - 1), st.floats(width=64), st.integers(0, 2**64 - 1),
    st.lists(st.floats(width=32), max_size=40), st.text(max_size=8)), min_size=1, max_size=30))
def test_random_blocks(blocks):
    payloads = [accel_payload(t0_ns=t, rate_hz=r, seq=s, samples=np.array(v, np.float32),
                              sensor=name) for t, r, s, v, name in blocks]
    assert_same(payloads, batches=(1, 7, 4096))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.binary(max_size=40), min_size=1, max_size=12))
def test_random_bytes_never_disagree(payloads):
    """Arbitrary bytes: either both paths read them alike, or both reject them."""
    assert_same(payloads, batches=(1, 4096))


# -- the schema check -------------------------------------------------------------
def _fds_with(edit) -> bytes:
    fdp = descriptor_pb2.FileDescriptorProto()
    fdp.CopyFrom(schemas.file_descriptor_proto())
    edit(fdp)
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(fdp)
    return fds.SerializeToString()


def _accel_msg(fdp):
    return next(m for m in fdp.message_type if m.name == "AccelBlock")


@pytest.mark.parametrize("edit", [
    lambda f: _accel_msg(f).field.add(name="extra", number=6, type=5, label=1),
    lambda f: setattr(_accel_msg(f).field[2], "type", descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE),
    lambda f: setattr(_accel_msg(f).field[0], "number", 9),
    lambda f: setattr(_accel_msg(f).field[3], "type", descriptor_pb2.FieldDescriptorProto.TYPE_INT64),
    lambda f: setattr(f, "syntax", "proto2"),
    lambda f: setattr(f, "package", "other"),
])
def test_a_schema_not_exactly_the_contracts_gets_no_fast_decoder(edit):
    data = _fds_with(edit)
    assert not fpm.schema_is_contract(data, ACCEL)
    assert fpm.FastProtobufDecoderFactory().decoder_for("protobuf", _schema(ACCEL, data)) is None


def test_contract_schema_and_other_messages():
    factory = fpm.FastProtobufDecoderFactory()
    assert fpm.schema_is_contract(schemas.file_descriptor_set_bytes(), ACCEL)
    assert factory.decoder_for("protobuf", _schema(SPEED)) is not None
    assert factory.decoder_for("protobuf", _schema(schemas.PASS_EVENT)) is None
    assert factory.decoder_for("json", _schema(ACCEL)) is None
    assert factory.decoder_for("protobuf", _schema(ACCEL, b"\xff garbage")) is None


def test_batches_from_a_written_log_equal_the_generic_path(tmp_path):
    """Every accelerometer and speed message of a protobuf log, both ways."""
    from mcap.reader import NonSeekingReader

    rec = make_recording(duration_s=2.0, nan_at=(5, 700), dropped=((300, 450),), seed=3)
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding="protobuf", compression="lz4", block_samples=64)
    by_topic: dict[str, list[bytes]] = {}
    with open(path, "rb") as fh:
        for _, channel, message in NonSeekingReader(fh).iter_messages(log_time_order=False):
            by_topic.setdefault(channel.topic, []).append(message.data)
    for topic in ACCEL_TOPICS:
        assert by_topic[topic]
        assert_same(by_topic[topic], ACCEL, batches=(5, 4096))
    assert_same(by_topic[SPEED_TOPIC], SPEED, batches=(5, 4096))


def test_same_length_payloads_with_shifted_fields_are_not_confused():
    """A varint one byte longer swallows what the first payload has as the next tag."""
    a = f_varint(1, 5) + f_double(2, 1000.0)
    b = b"\x08\x85\x11" + f_varint(4, 1) * 4
    assert len(a) == len(b)
    assert_same([a, b])
    assert fp.decode_one(b, ACCEL)["seq"] == 1
