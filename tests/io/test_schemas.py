import json

from google.protobuf import descriptor_pb2

from pipeline.io.mcap import schemas


def test_descriptor_set_matches_contract_field_table():
    fds = descriptor_pb2.FileDescriptorSet.FromString(schemas.file_descriptor_set_bytes())
    (fd,) = fds.file
    assert fd.package == "roller" and fd.syntax == "proto3"
    F = descriptor_pb2.FieldDescriptorProto
    got = {m.name: {f.name: (f.number, f.type, f.label) for f in m.field} for m in fd.message_type}
    assert got["AccelBlock"] == {
        "t0_ns": (1, F.TYPE_INT64, F.LABEL_OPTIONAL),
        "rate_hz": (2, F.TYPE_DOUBLE, F.LABEL_OPTIONAL),
        "samples": (3, F.TYPE_FLOAT, F.LABEL_REPEATED),
        "seq": (4, F.TYPE_UINT64, F.LABEL_OPTIONAL),
        "sensor": (5, F.TYPE_STRING, F.LABEL_OPTIONAL),
    }
    assert got["SpeedSample"] == {"t_ns": (1, F.TYPE_INT64, F.LABEL_OPTIONAL),
                                  "rpm": (2, F.TYPE_DOUBLE, F.LABEL_OPTIONAL)}
    assert got["PassEvent"] == {"t_ns": (1, F.TYPE_INT64, F.LABEL_OPTIONAL),
                                "pass": (2, F.TYPE_INT32, F.LABEL_OPTIONAL),
                                "event": (3, F.TYPE_STRING, F.LABEL_OPTIONAL)}
    samples = next(f for f in fd.message_type[0].field if f.name == "samples")
    assert samples.options.packed


def test_packed_wire_format():
    # Field 3, wire type 2 (length-delimited): one tag byte 0x1a, then 4 bytes per float.
    cls = schemas.message_class(schemas.ACCEL_BLOCK)
    msg = cls()
    msg.samples.extend([1.0, 2.0, 3.0])
    assert msg.SerializeToString() == bytes([0x1A, 12]) + b"".join(
        __import__("struct").pack("<f", x) for x in (1.0, 2.0, 3.0))


def test_json_schemas_name_the_contract_fields():
    for name, fields in ((schemas.ACCEL_BLOCK, {"t0_ns", "rate_hz", "samples", "seq", "sensor"}),
                         (schemas.SPEED_SAMPLE, {"t_ns", "rpm"}),
                         (schemas.PASS_EVENT, {"t_ns", "pass", "event"})):
        doc = json.loads(schemas.json_schema_bytes(name))
        assert set(doc["properties"]) == fields
        assert doc["title"] == name
