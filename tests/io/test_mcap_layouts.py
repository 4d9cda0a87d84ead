"""Files written directly with the official mcap Writer, in layouts the project's
writer does not produce."""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

import pipeline.io as pio
from pipeline.errors import InputError
from pipeline.io.mcap import schemas
from pipeline.model import Machine
from pipeline.recording import FLAG_DROPPED, FLAG_NAN

T0 = 1_700_000_000_000_000_000


def _accel_json(t0_ns, rate, samples, seq):
    return json.dumps({"t0_ns": t0_ns, "rate_hz": rate, "samples": samples, "seq": seq}).encode()


def _accel_pb(t0_ns, rate, samples, seq):
    msg = schemas.message_class(schemas.ACCEL_BLOCK)(t0_ns=t0_ns, rate_hz=rate, seq=seq)
    msg.samples.extend(samples)
    return msg.SerializeToString()


def write_log(path, *, encoding="json", late_channel=False, block=50, n_blocks=20,
              rate_front=500.0, **writer_kw):
    """A log whose rear channel may be registered only after other messages."""
    enc = _accel_json if encoding == "json" else _accel_pb
    schema_enc = "jsonschema" if encoding == "json" else "protobuf"
    data = (schemas.json_schema_bytes if encoding == "json"
            else lambda _n: schemas.file_descriptor_set_bytes())
    with open(path, "wb") as fh:
        w = Writer(fh, **writer_kw)
        w.start()
        w.add_metadata("roller", Machine.paper().to_mapping())
        sid = w.register_schema(schemas.ACCEL_BLOCK, schema_enc, data(schemas.ACCEL_BLOCK))
        drum = w.register_channel("/drum/accel", encoding, sid)
        front = w.register_channel("/frame/front/accel", encoding, sid)
        rear = None if late_channel else w.register_channel("/frame/rear/accel", encoding, sid)
        expect = {"drum_accel": [], "frame_front_accel": [], "frame_rear_accel": []}
        for k in range(n_blocks):
            t_blk = T0 + k * block * 1_000_000  # drum at 1 kHz
            v = [float(k * block + i) for i in range(block)]
            w.add_message(drum, log_time=t_blk + block * 1_000_000,
                          data=enc(t_blk, 1000.0, v, k), publish_time=t_blk)
            expect["drum_accel"] += v
            vf = [float(-i) for i in range(block // 2)]
            t_f = T0 + round(k * (block // 2) / rate_front * 1e9)
            w.add_message(front, log_time=t_blk + block * 1_000_000,
                          data=enc(t_f, rate_front, vf, k), publish_time=t_blk)
            expect["frame_front_accel"] += vf
            if late_channel and k == n_blocks // 2:
                rear = w.register_channel("/frame/rear/accel", encoding, sid)
            if rear is not None and (not late_channel or k >= n_blocks // 2):
                w.add_message(rear, log_time=t_blk + block * 1_000_000,
                              data=enc(t_blk, 1000.0, v, k), publish_time=t_blk)
                expect["frame_rear_accel"] += v
        w.finish()
    return expect


LAYOUTS = {
    "unchunked": dict(use_chunking=False),
    "no_index": dict(index_types=IndexType.NONE),
    "no_summary": dict(index_types=IndexType.NONE, repeat_channels=False, repeat_schemas=False,
                       use_statistics=False, use_summary_offsets=False),
    "small_chunks_lz4": dict(chunk_size=512, compression=CompressionType.LZ4),
    "uncompressed": dict(compression=CompressionType.NONE),
    "unchunked_no_summary": dict(use_chunking=False, index_types=IndexType.NONE,
                                 repeat_channels=False, repeat_schemas=False,
                                 use_statistics=False, use_summary_offsets=False),
}


@pytest.mark.parametrize("encoding", ["json", "protobuf"])
@pytest.mark.parametrize("layout", sorted(LAYOUTS))
def test_official_writer_layouts(tmp_path, layout, encoding):
    path = tmp_path / "log.mcap"
    expect = write_log(path, encoding=encoding, **LAYOUTS[layout])
    rec = pio.read(path)
    for name, values in expect.items():
        ch = rec.channels[name]
        assert np.array_equal(ch.values, np.float32(values)), name
        assert not ch.flags.any()
    assert rec.channels["frame_front_accel"].rate_hz == 500.0
    assert rec.machine == Machine.paper()


def test_channel_registered_late(tmp_path):
    path = tmp_path / "late.mcap"
    expect = write_log(path, late_channel=True, chunk_size=2048)
    rec = pio.read(path)
    rear = rec.channels["frame_rear_accel"]
    assert np.array_equal(rear.values, np.float32(expect["frame_rear_accel"]))
    # The rear channel starts later; times count from the earliest sample of the file.
    assert rear.t0_s == pytest.approx(10 * 50 / 1000.0)
    assert rec.channels["drum_accel"].t0_s == 0.0


def test_json_null_and_nan_strings_and_string_times(tmp_path):
    """Other JSON writers: int64 as strings (protobuf JSON mapping), "NaN" text."""
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    sid = w.register_schema(schemas.ACCEL_BLOCK, "jsonschema",
                            schemas.json_schema_bytes(schemas.ACCEL_BLOCK))
    ch = w.register_channel("/drum/accel", "json", sid)
    for k in range(3):
        payload = {"t0_ns": str(T0 + k * 4_000_000), "rate_hz": 1000.0, "seq": str(k),
                   "samples": [1.0, None, "NaN", 2.0]}
        w.add_message(ch, log_time=T0 + k, data=json.dumps(payload).encode(), publish_time=0)
    w.finish()
    path = tmp_path / "strings.mcap"
    path.write_bytes(buf.getvalue())
    rec = pio.read(path, machine_file="paper")
    drum = rec.channels["drum_accel"]
    assert len(drum) == 12
    assert drum.count(FLAG_NAN) == 6 and drum.count(FLAG_DROPPED) == 0
    assert any("missing channel" in str(w) for w in rec.warnings)


def test_unknown_schema_is_reported_not_fatal(tmp_path):
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    w.add_metadata("roller", Machine.paper().to_mapping())
    good = w.register_schema(schemas.ACCEL_BLOCK, "jsonschema",
                             schemas.json_schema_bytes(schemas.ACCEL_BLOCK))
    odd = w.register_schema("other.Thing", "jsonschema", b"{}")
    drum = w.register_channel("/drum/accel", "json", good)
    front = w.register_channel("/frame/front/accel", "json", odd)
    cbor = w.register_channel("/frame/rear/accel", "cbor", 0)
    extra = w.register_channel("/camera/image", "json", 0)
    for k in range(2):
        w.add_message(drum, log_time=k, publish_time=0,
                      data=_accel_json(T0 + k * 3_000_000, 1000.0, [1.0, 2.0, 3.0], k))
        w.add_message(front, log_time=k, publish_time=0, data=b"{}")
        w.add_message(cbor, log_time=k, publish_time=0, data=b"\xa0")
        w.add_message(extra, log_time=k, publish_time=0, data=b"{}")
    w.add_message(drum, log_time=5, publish_time=0, data=b"{not json")
    w.finish()
    path = tmp_path / "odd.mcap"
    path.write_bytes(buf.getvalue())
    rec = pio.read(path)
    assert list(rec.channels) == ["drum_accel"]
    text = "\n".join(str(x) for x in rec.warnings)
    assert "unknown schema 'other.Thing'" in text and "/frame/front/accel" in text
    assert "no decoder for message encoding 'cbor'" in text
    assert "1 undecodable message(s) skipped" in text
    assert "/camera/image" not in text  # outside the contract: ignored


def test_no_machine_anywhere_is_an_input_error(tmp_path):
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    sid = w.register_schema(schemas.ACCEL_BLOCK, "jsonschema",
                            schemas.json_schema_bytes(schemas.ACCEL_BLOCK))
    ch = w.register_channel("/drum/accel", "json", sid)
    w.add_message(ch, log_time=1, publish_time=0, data=_accel_json(T0, 1000.0, [1.0], 0))
    w.finish()
    path = tmp_path / "nomachine.mcap"
    path.write_bytes(buf.getvalue())
    with pytest.raises(InputError, match="no machine parameters"):
        pio.read(path)


def test_bad_machine_metadata_is_an_input_error(tmp_path):
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    meta = Machine.paper().to_mapping()
    meta["m1_kg"] = "heavy"
    w.add_metadata("roller", meta)
    sid = w.register_schema(schemas.ACCEL_BLOCK, "jsonschema",
                            schemas.json_schema_bytes(schemas.ACCEL_BLOCK))
    ch = w.register_channel("/drum/accel", "json", sid)
    w.add_message(ch, log_time=1, publish_time=0, data=_accel_json(T0, 1000.0, [1.0], 0))
    w.finish()
    path = tmp_path / "badmachine.mcap"
    path.write_bytes(buf.getvalue())
    with pytest.raises(InputError, match="m1_kg"):
        pio.read(path)


def test_speed_sample_with_a_bad_clock_is_left_out(tmp_path):
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    sid = w.register_schema(schemas.ACCEL_BLOCK, "jsonschema",
                            schemas.json_schema_bytes(schemas.ACCEL_BLOCK))
    spid = w.register_schema(schemas.SPEED_SAMPLE, "jsonschema",
                             schemas.json_schema_bytes(schemas.SPEED_SAMPLE))
    drum = w.register_channel("/drum/accel", "json", sid)
    speed = w.register_channel("/vibrator/speed", "json", spid)
    for k in range(10):
        w.add_message(drum, log_time=k, publish_time=0,
                      data=_accel_json(T0 + k * 100_000_000, 1000.0, [0.5] * 100, k))
        t_ns = 0 if k == 4 else T0 + k * 100_000_000  # one sample stamped at the epoch
        w.add_message(speed, log_time=k, publish_time=0,
                      data=json.dumps({"t_ns": t_ns, "rpm": 1800.0 + k}).encode())
    w.finish()
    path = tmp_path / "clock.mcap"
    path.write_bytes(buf.getvalue())
    rec = pio.read(path, machine_file="paper")
    assert rec.t0_ns == T0
    assert rec.speed.t_s.size == 9 and 1804.0 not in rec.speed.rpm
    assert np.allclose(rec.speed.t_s, [0.1 * k for k in range(10) if k != 4])
    assert any("1 speed sample(s) timed more than 60 s outside" in str(x) for x in rec.warnings)


def test_protobuf_decoded_through_the_schema_in_the_file(tmp_path):
    """Another logger's roller.proto: other field numbers, an extra field, a double
    for samples. Decoding goes by the file's FileDescriptorSet, so it reads."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    F = descriptor_pb2.FieldDescriptorProto
    fdp = descriptor_pb2.FileDescriptorProto(name="vendor/roller.proto", package="roller",
                                             syntax="proto3")
    msg = fdp.message_type.add(name="AccelBlock")
    for name, num, typ, label in (("samples", 1, F.TYPE_DOUBLE, F.LABEL_REPEATED),
                                  ("firmware", 2, F.TYPE_STRING, F.LABEL_OPTIONAL),
                                  ("seq", 9, F.TYPE_UINT64, F.LABEL_OPTIONAL),
                                  ("rate_hz", 12, F.TYPE_DOUBLE, F.LABEL_OPTIONAL),
                                  ("t0_ns", 15, F.TYPE_INT64, F.LABEL_OPTIONAL)):
        msg.field.add(name=name, number=num, type=typ, label=label)
    fds = descriptor_pb2.FileDescriptorSet(file=[fdp])
    pool = descriptor_pool.DescriptorPool()
    pool.Add(fdp)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName("roller.AccelBlock"))
    buf = io.BytesIO()
    w = Writer(buf)
    w.start()
    sid = w.register_schema("roller.AccelBlock", "protobuf", fds.SerializeToString())
    ch = w.register_channel("/drum/accel", "protobuf", sid)
    for k in range(4):
        m = cls(t0_ns=T0 + k * 5_000_000, rate_hz=1000.0, seq=k, firmware="v2")
        m.samples.extend([k + 0.25 * i for i in range(5)])
        w.add_message(ch, log_time=k, publish_time=0, data=m.SerializeToString())
    w.finish()
    path = tmp_path / "vendor.mcap"
    path.write_bytes(buf.getvalue())
    rec = pio.read(path, machine_file="paper")
    drum = rec.channels["drum_accel"]
    want = np.float32([k + 0.25 * i for k in range(4) for i in range(5)])
    assert np.array_equal(drum.values, want) and not drum.flags.any()
