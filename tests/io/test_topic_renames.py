"""An input mapping that only renames topics (no ``field``): a log written with the
contract's own schemas on other topic names reads as the contract log does."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from pipeline.io.input_map import parse_input_table
from pipeline.io.mcap.reader import read as read_mcap
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import AmplitudeSeries

from .conftest import make_recording

RENAMES = {"/drum/accel": "/imu/drum", "/frame/front/accel": "/imu/front",
           "/vibrator/speed": "/engine/vib_rpm", "/pass/event": "/ops/pass",
           "/vibrator/amplitude": "/ops/amplitude"}
MAPPING = {"drum_accel": {"topic": "/imu/drum"}, "frame_front_accel": {"topic": "/imu/front"},
           "vibrator_rpm": {"topic": "/engine/vib_rpm"}, "pass": {"topic": "/ops/pass"},
           "amplitude": {"topic": "/ops/amplitude"}}


def _renamed_copy(src, dst, renames, schema_names=None):
    """``src`` rewritten with its topics renamed (and schemas renamed, if asked)."""
    schema_names = schema_names or {}
    with open(src, "rb") as fin, open(dst, "wb") as fout:
        reader = make_reader(fin)
        w = Writer(fout, compression=CompressionType.NONE)
        w.start(profile="", library="test")
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        sids, cids = {}, {}
        for schema, channel, msg in reader.iter_messages(log_time_order=False):
            if schema.id not in sids:
                sids[schema.id] = w.register_schema(schema_names.get(schema.name, schema.name),
                                                    schema.encoding, schema.data)
            if channel.id not in cids:
                cids[channel.id] = w.register_channel(renames.get(channel.topic, channel.topic),
                                                      channel.message_encoding, sids[schema.id])
            w.add_message(cids[channel.id], log_time=msg.log_time, data=msg.data,
                          publish_time=msg.publish_time, sequence=msg.sequence)
        w.finish()


@pytest.mark.parametrize("encoding", ["json", "protobuf"])
def test_renamed_topics_read_as_the_contract_log(tmp_path, encoding):
    rec = make_recording()
    rec.amplitude = AmplitudeSeries(np.array([0.0, 1.5]), np.array([2.0, 1.0]))
    src, dst = tmp_path / "contract.mcap", tmp_path / "renamed.mcap"
    write_mcap(src, rec, encoding=encoding)
    _renamed_copy(src, dst, RENAMES)
    want = read_mcap(src)
    got = read_mcap(dst, input_map=parse_input_table(MAPPING, "renames.toml"))
    assert set(got.channels) == set(want.channels)
    for name, ch in want.channels.items():
        assert np.array_equal(got.channels[name].values, ch.values, equal_nan=True)
        assert got.channels[name].rate_hz == ch.rate_hz and got.channels[name].t0_s == ch.t0_s
    assert np.array_equal(got.speed.t_s, want.speed.t_s)
    assert np.array_equal(got.speed.rpm, want.speed.rpm)
    assert got.pass_markers == want.pass_markers
    assert np.array_equal(got.amplitude.t_s, want.amplitude.t_s)
    assert np.array_equal(got.amplitude.m0r_kgm, want.amplitude.m0r_kgm)
    assert [str(w) for w in got.warnings] == [str(w) for w in want.warnings]
    assert any("drum_accel <- topic /imu/drum (the contract's own message" in p
               for p in got.processing)


def test_a_renamed_topic_without_the_contract_schema_is_named(tmp_path):
    src, dst = tmp_path / "contract.mcap", tmp_path / "renamed.mcap"
    write_mcap(src, make_recording(), encoding="json")
    _renamed_copy(src, dst, RENAMES, schema_names={"roller.AccelBlock": "vendor.Imu"})
    got = read_mcap(dst, input_map=parse_input_table(
        {"drum_accel": {"topic": "/imu/drum"}, "vibrator_rpm": {"topic": "/engine/vib_rpm"}},
        "renames.toml"))
    (w,) = [w for w in got.warnings if w.channel == "/imu/drum" and "not decodable" in str(w)]
    assert "unknown schema 'vendor.Imu' (expected 'roller.AccelBlock')" in str(w)
    assert "mapped without a field must carry the contract's message" in str(w)
    assert w.t_s is not None  # the first skipped message's time
    assert "drum_accel" not in got.channels
    assert got.speed is not None and got.speed.t_s.size  # the good channel beside it kept
