"""Round trips through the project's MCAP writer, and the file checked with the
official reader against the contract."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from mcap.reader import NonSeekingReader, make_reader
from mcap_protobuf.decoder import DecoderFactory

import pipeline.io as pio
from pipeline.io.mcap.reader import JsonDecoderFactory
from pipeline.io.mcap.writer import write_mcap
from pipeline.recording import FLAG_DROPPED, FLAG_NAN

from .conftest import T0_NS, make_recording, same_values

ENCODINGS = ("json", "protobuf")
COMPRESSIONS = ("zstd", "lz4", "none")


def check_same(rec, back, *, markers=True):
    assert back.t0_ns == rec.t0_ns
    assert set(back.channels) == set(rec.channels)
    for name, ch in rec.channels.items():
        got = back.channels[name]
        assert got.rate_hz == ch.rate_hz
        assert got.t0_s == pytest.approx(ch.t0_s, abs=1e-9)
        assert len(got) == len(ch)
        assert same_values(got.values, ch.values)
        # The writer's flags come back exactly (no clipping in these signals).
        assert np.array_equal(got.flags, ch.flags)
        assert got.sensor == ch.sensor
    assert np.allclose(back.speed.t_s, rec.speed.t_s, atol=1e-9, rtol=0)
    assert np.array_equal(back.speed.rpm, rec.speed.rpm)
    if markers:
        assert [(m.pass_no, m.event) for m in back.pass_markers] == [
            (m.pass_no, m.event) for m in rec.pass_markers]
        assert np.allclose([m.t_s for m in back.pass_markers],
                           [m.t_s for m in rec.pass_markers], atol=1e-9)
    assert back.machine == rec.machine
    assert back.complete_until_s is None


@pytest.mark.parametrize("encoding", ENCODINGS)
@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_round_trip_every_encoding_and_compression(tmp_path, encoding, compression):
    rec = make_recording(nan_at=(7, 450, 2999), dropped=((1000, 1200),))
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding=encoding, compression=compression)
    back = pio.read(path)
    check_same(rec, back)
    assert back.format == "mcap" and back.source == "log.mcap"
    for ch in back.channels.values():
        assert ch.count(FLAG_NAN) == 3
        assert ch.count(FLAG_DROPPED) == 200
    assert back.machine_source == "roller metadata record"
    assert back.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("chunked,summary", [(False, False), (False, True), (True, False)])
def test_round_trip_other_layouts(tmp_path, chunked, summary):
    rec = make_recording(nan_at=(3,))
    path = tmp_path / "log.mcap"
    write_mcap(path, rec, encoding="protobuf", chunked=chunked, summary=summary,
               block_samples=64, chunk_size=4096)
    check_same(rec, pio.read(path))


def test_channels_at_different_rates(tmp_path):
    rec = make_recording(rates_hz=(2000.0, 500.0, 250.0))
    path = tmp_path / "rates.mcap"
    write_mcap(path, rec, encoding="json", block_samples=50)
    back = pio.read(path)
    check_same(rec, back)
    assert [back.channels[n].rate_hz for n in rec.channels] == [2000.0, 500.0, 250.0]


def test_deterministic_bytes(tmp_path):
    for enc in ENCODINGS:
        a, b = tmp_path / f"a_{enc}.mcap", tmp_path / f"b_{enc}.mcap"
        write_mcap(a, make_recording(seed=3), encoding=enc)
        write_mcap(b, make_recording(seed=3), encoding=enc)
        assert a.read_bytes() == b.read_bytes()


def test_no_pass_markers_option(tmp_path):
    path = tmp_path / "nomarks.mcap"
    write_mcap(path, make_recording(), pass_markers=False)
    with open(path, "rb") as fh:
        topics = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert "/pass/event" not in topics
    assert pio.read(path).pass_markers == []


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_official_reader_sees_the_contract(tmp_path, encoding):
    rec = make_recording(nan_at=(5,), dropped=((300, 400),))
    path = tmp_path / "c.mcap"
    write_mcap(path, rec, encoding=encoding, block_samples=100)
    with open(path, "rb") as fh:
        reader = make_reader(fh, decoder_factories=[JsonDecoderFactory(), DecoderFactory()])
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id] for c in summary.channels.values()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        decoded = list(reader.iter_decoded_messages(log_time_order=False))
    assert {t: s.name for t, s in topics.items()} == {
        "/drum/accel": "roller.AccelBlock", "/frame/front/accel": "roller.AccelBlock",
        "/frame/rear/accel": "roller.AccelBlock", "/vibrator/speed": "roller.SpeedSample",
        "/pass/event": "roller.PassEvent"}
    want_enc = "jsonschema" if encoding == "json" else "protobuf"
    assert {s.encoding for s in topics.values()} == {want_enc}
    assert set(meta["roller"]) >= {"m1_kg", "m2_kg", "m3_kgm2", "m23_kgm", "k2_n_per_m",
                                   "k3_n_per_m", "a_m", "b_m", "m0r_kgm", "machine_id"}
    assert float(meta["roller"]["m1_kg"]) == 2000.0
    drum = [d for _, c, _, d in decoded if c.topic == "/drum/accel"]
    field = (lambda o, k: o[k]) if encoding == "json" else getattr
    # 3000 samples in blocks of 100, block 3 (samples 300-399) dropped.
    assert [field(d, "seq") for d in drum] == [k for k in range(30) if k != 3]
    first = drum[0]
    assert field(first, "t0_ns") == T0_NS
    assert field(first, "rate_hz") == 1000.0
    s = list(field(first, "samples"))
    assert len(s) == 100
    assert (s[5] is None) if encoding == "json" else np.isnan(s[5])
    log_times = [m.log_time for _, _, m, _ in decoded]
    assert log_times == sorted(log_times)
    # log_time of a block is its end: first block ends 0.1 s after T0.
    drum_msgs = [m for _, c, m, _ in decoded if c.topic == "/drum/accel"]
    assert drum_msgs[0].log_time == T0_NS + 100_000_000


def test_json_messages_are_plain_json(tmp_path):
    path = tmp_path / "j.mcap"
    write_mcap(path, make_recording(nan_at=(1,)), encoding="json", compression="none")
    with open(path, "rb") as fh:
        for _, ch, msg in NonSeekingReader(fh).iter_messages(log_time_order=False):
            obj = json.loads(msg.data)  # strict JSON: no NaN tokens
            assert "NaN" not in msg.data.decode()
            if ch.topic == "/vibrator/speed":
                assert set(obj) == {"t_ns", "rpm"}


def test_writer_is_atomic_on_failure(tmp_path):
    rec = make_recording()
    path = tmp_path / "x.mcap"
    path.write_bytes(b"old")
    bad = rec.channels["drum_accel"]
    rec.channels["drum_accel"] = type(bad)(bad.name, bad.t0_s, float("nan"), bad.values, bad.flags)
    with pytest.raises(ValueError):
        write_mcap(path, rec)
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["x.mcap"]


@pytest.mark.parametrize("encoding", ENCODINGS)
def test_reader_agrees_with_the_official_reader(tmp_path, encoding):
    """Every block the official reader decodes sits at its place in our channel."""
    rec = make_recording(nan_at=(11,), dropped=((500, 700),))
    path = tmp_path / "x.mcap"
    write_mcap(path, rec, encoding=encoding, block_samples=100)
    back = pio.read(path)
    field = (lambda o, k: o[k]) if encoding == "json" else getattr
    with open(path, "rb") as fh:
        reader = NonSeekingReader(fh, decoder_factories=[JsonDecoderFactory(), DecoderFactory()])
        n_blocks = 0
        for _, ch, _, obj in reader.iter_decoded_messages(log_time_order=False):
            if ch.topic != "/frame/rear/accel":
                continue
            got = back.channels["frame_rear_accel"]
            i = round((field(obj, "t0_ns") - back.t0_ns) / 1e9 * got.rate_hz - got.t0_s)
            samples = np.array([np.nan if v is None else v for v in field(obj, "samples")],
                               dtype=np.float32)
            assert same_values(got.values[i:i + samples.size], samples)
            n_blocks += 1
    assert n_blocks == 30 - 2
