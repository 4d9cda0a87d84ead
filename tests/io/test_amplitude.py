"""The amplitude setting (contract v3 ``/vibrator/amplitude``, CSV ``m0r_kgm``)
through the writers and readers: times and values back as written, bad entries
named by file, channel and time without losing the good ones beside them."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.records import Message
from mcap.writer import CompressionType, Writer

from pipeline.io.amplitude import checked_amplitude
from pipeline.io.csv.reader import read as read_csv
from pipeline.io.csv.writer import write_csv
from pipeline.io.input_map import parse_input_table
from pipeline.io.machine_file import write_machine_toml
from pipeline.io.mcap import fast_protobuf_factory as fpm
from pipeline.io.mcap import schemas
from pipeline.io.mcap.collect import Collector
from pipeline.io.mcap.reader import read as read_mcap
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import AMPLITUDE_TOPIC, AmplitudeSeries

from .conftest import make_recording

SETTINGS = AmplitudeSeries(np.array([0.25, 1.0, 1.0, 2.125]), np.array([2.0, 1.0, 1.0, 2.0]))


def _with(settings: AmplitudeSeries | None):
    return dataclasses.replace(make_recording(), amplitude=settings)


def _own(rec, topic: str = AMPLITUDE_TOPIC) -> list:
    return [w for w in rec.warnings if w.channel == topic]


@pytest.mark.parametrize("encoding", ["json", "protobuf"])
def test_mcap_gives_back_every_setting_to_the_nanosecond(tmp_path, encoding):
    rec = _with(SETTINGS)
    path = tmp_path / f"amp_{encoding}.mcap"
    write_mcap(path, rec, encoding=encoding)
    got = read_mcap(path)
    assert got.t0_ns == rec.t0_ns
    assert np.max(np.abs(got.amplitude.t_s - SETTINGS.t_s)) <= 1e-9
    assert np.array_equal(got.amplitude.m0r_kgm, SETTINGS.m0r_kgm)  # repeats kept, silently
    assert not _own(got)
    assert got.amplitude.at(1.5) == 1.0 and np.isnan(got.amplitude.at(0.0))


def test_a_log_without_the_setting_reads_none_and_keeps_its_schema(tmp_path):
    path = tmp_path / "none.mcap"
    write_mcap(path, _with(None), encoding="protobuf")
    assert read_mcap(path).amplitude is None
    fds = descriptor_pb2.FileDescriptorSet.FromString(schemas.file_descriptor_set_bytes())
    assert "AmplitudeSetting" not in [m.name for m in fds.file[0].message_type]
    assert b"AmplitudeSetting" not in path.read_bytes()


@pytest.mark.parametrize(("encoding", "bad"), [("json", np.nan), ("protobuf", 0.0),
                                               ("protobuf", -1.0), ("protobuf", np.inf)])
def test_a_bad_moment_is_left_out_naming_topic_and_time(tmp_path, encoding, bad):
    settings = AmplitudeSeries(np.array([0.25, 1.5, 2.0]), np.array([2.0, bad, 1.0]))
    path = tmp_path / "bad.mcap"
    write_mcap(path, _with(settings), encoding=encoding)
    got = read_mcap(path)
    assert got.amplitude.t_s.tolist() == pytest.approx([0.25, 2.0], abs=1e-9)
    assert got.amplitude.m0r_kgm.tolist() == [2.0, 1.0]
    (w,) = _own(got)
    assert w.file == "bad.mcap" and w.t_s == pytest.approx(1.5, abs=1e-9)
    text = str(w)
    assert AMPLITUDE_TOPIC in text and "t=1.500 s" in text and "left out" in text
    assert w.t_iso.startswith("2025-06-15T")


def test_settings_far_outside_the_data_are_left_out(tmp_path):
    settings = AmplitudeSeries(np.array([-1000.0, 0.5, 2.0, 5000.0]),
                               np.array([1.5, 2.0, 1.0, 1.5]))
    path = tmp_path / "stray.mcap"
    write_mcap(path, _with(settings), encoding="json")
    got = read_mcap(path)
    assert got.amplitude.t_s.tolist() == pytest.approx([0.5, 2.0], abs=1e-9)
    assert got.amplitude.m0r_kgm.tolist() == [2.0, 1.0]
    (w,) = _own(got)
    assert "2 amplitude setting(s) timed more than 60 s outside" in str(w)
    assert w.t_s == pytest.approx(-1000.0)


def test_settings_out_of_order_are_sorted_and_none_left_is_none():
    rec = _with(None)
    got = checked_amplitude(np.array([2.0, 0.5, 1.0]), np.array([1.0, 2.0, 1.5]), rec, "m0r_kgm")
    assert got.t_s.tolist() == [0.5, 1.0, 2.0] and got.m0r_kgm.tolist() == [2.0, 1.5, 1.0]
    (w,) = _own(rec, "m0r_kgm")
    assert "1 amplitude setting(s) out of time order; sorted" in str(w) and w.t_s == 0.5
    assert checked_amplitude(np.array([1.0]), np.array([0.0]), rec, "m0r_kgm") is None


def _raw_log(path, messages, metadata, vendor=()):
    """A JSON MCAP log of ``(topic, payload)`` in file order, log time the payload's
    (``vendor``: topics of a vendor's schema-less JSON, timed by ``ts_us``)."""
    names = {"/drum/accel": schemas.ACCEL_BLOCK, "/vibrator/speed": schemas.SPEED_SAMPLE,
             AMPLITUDE_TOPIC: schemas.AMPLITUDE_SETTING}
    with open(path, "wb") as fh:
        w = Writer(fh, compression=CompressionType.NONE)
        w.start(profile="", library="test")
        w.add_metadata("roller", metadata)
        ids = {}
        for topic, name in names.items():
            sid = w.register_schema(name, "jsonschema", schemas.json_schema_bytes(name))
            ids[topic] = w.register_channel(topic, "json", sid)
        for topic in vendor:
            ids[topic] = w.register_channel(topic, "json", 0)
        for topic, payload in messages:
            t = payload.get("t0_ns", payload.get("t_ns", payload.get("ts_us", 0) * 1000))
            w.add_message(ids[topic], log_time=t, publish_time=t,
                          data=json.dumps(payload).encode())
        w.finish()


def test_a_clock_step_is_taken_out_of_the_settings(tmp_path):
    t0, s, hour = 1_750_000_000_000_000_000, 10**9, 3600 * 10**9
    jump = t0 + 8 * s

    def back(t):  # the logger's clock set back an hour at 8 s
        return t - hour if t >= jump else t

    msgs = []
    for k in range(150):
        t = t0 + k * s // 10
        msgs.append(("/drum/accel", {"t0_ns": back(t), "rate_hz": 1000.0, "seq": k,
                                     "samples": [float(i % 7) for i in range(100)]}))
        msgs.append(("/vibrator/speed", {"t_ns": back(t), "rpm": 1800.0}))
        if k in (10, 100):
            msgs.append((AMPLITUDE_TOPIC, {"t_ns": back(t), "m0r_kgm": 2.0 if k == 10 else 1.0}))
    path = tmp_path / "jump.mcap"
    _raw_log(path, msgs, Machine.paper().to_mapping())
    got = read_mcap(path)
    assert got.amplitude.t_s.tolist() == pytest.approx([1.0, 10.0], abs=1e-9)
    assert got.amplitude.m0r_kgm.tolist() == [2.0, 1.0]
    (w,) = _own(got)
    assert "1 amplitude setting(s)" in str(w) and "3600" in str(w)


def _blocks(t0_ns: int, seconds: int = 3) -> list:
    out = []
    for k in range(10 * seconds):
        t = t0_ns + k * 10**8
        out.append(("/drum/accel", {"t0_ns": t, "rate_hz": 1000.0, "seq": k,
                                    "samples": [float(i % 7) for i in range(100)]}))
        out.append(("/vibrator/speed", {"t_ns": t, "rpm": 1800.0}))
    return out


def test_a_vendor_topic_mapped_to_the_amplitude(tmp_path):
    t0 = 1_750_000_000_000_000_000
    vendor = "/sensors/unwucht"
    msgs = _blocks(t0)
    # the contract topic is left out: the mapping takes the channel from elsewhere
    msgs.append((AMPLITUDE_TOPIC, {"t_ns": t0, "m0r_kgm": 9.0}))
    for t_s, moment in ((0.0, 2.0), (1.0, 0.0), (2.0, 1.0)):
        msgs.append((vendor, {"ts_us": (t0 + round(t_s * 1e9)) // 1000, "moment": moment}))
    path = tmp_path / "vendor.mcap"
    _raw_log(path, msgs, Machine.paper().to_mapping(), vendor=(vendor,))
    table = {"amplitude": {"topic": vendor, "field": "moment", "time": "ts_us",
                           "time_unit": "us"}}
    got = read_mcap(path, input_map=parse_input_table(table, "profile.toml"))
    assert got.amplitude.t_s.tolist() == pytest.approx([0.0, 2.0], abs=1e-9)
    assert got.amplitude.m0r_kgm.tolist() == [2.0, 1.0]
    (w,) = _own(got, vendor)
    assert w.t_s == pytest.approx(1.0) and "left out" in str(w)
    assert any("amplitude <- topic /sensors/unwucht field moment" in p for p in got.processing)
    assert got.channels["drum_accel"].rate_hz == pytest.approx(1000.0)
    assert "amplitude" not in got.channels


def test_the_batched_protobuf_path_equals_the_generic_one():
    from mcap.records import Schema
    from mcap_protobuf.decoder import DecoderFactory

    schema = Schema(id=1, name=schemas.AMPLITUDE_SETTING, encoding="protobuf",
                    data=schemas.file_descriptor_set_bytes(amplitude=True))
    fast = fpm.FastProtobufDecoderFactory().decoder_for("protobuf", schema)
    generic = DecoderFactory().decoder_for("protobuf", schema)
    assert fast is not None and generic is not None
    cls = schemas.message_class(schemas.AMPLITUDE_SETTING)
    payloads = [cls(t_ns=1_750_000_000_000_000_000 + k, m0r_kgm=v).SerializeToString()
                for k, v in enumerate([2.0, 1.0, 0.0, -3.5, np.inf, 1e-300])]
    payloads.append(b"")  # every field at its default
    want = Collector()
    for p in payloads:
        want.add(AMPLITUDE_TOPIC, generic(p))
    for batch in (1, 3, 4096):
        got = Collector()
        bc = fpm.BatchCollector(got, lambda *a: pytest.fail("no generic fallback"),
                                "/vibrator/speed", amplitude_topic=AMPLITUDE_TOPIC, batch=batch)
        for i, p in enumerate(payloads):
            msg = Message(channel_id=1, sequence=i, log_time=i, publish_time=i, data=p)
            assert bc.offer(AMPLITUDE_TOPIC, fast, msg)
        bc.flush()
        assert bytes(got.amplitude_t_ns) == bytes(want.amplitude_t_ns)
        assert bytes(got.amplitude_m0r_kgm) == bytes(want.amplitude_m0r_kgm)


def test_schemas_are_the_contracts_field_table():
    F = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet.FromString(
        schemas.file_descriptor_set_bytes(phase_pulse=True, amplitude=True))
    msg = next(m for m in fds.file[0].message_type if m.name == "AmplitudeSetting")
    assert {f.name: (f.number, f.type) for f in msg.field} == {
        "t_ns": (1, F.TYPE_INT64), "m0r_kgm": (2, F.TYPE_DOUBLE)}
    # a log with the pulse but not the setting keeps the bytes it had before v3
    assert b"AmplitudeSetting" not in schemas.file_descriptor_set_bytes(phase_pulse=True)
    doc = json.loads(schemas.json_schema_bytes(schemas.AMPLITUDE_SETTING))
    assert set(doc["properties"]) == {"t_ns", "m0r_kgm"}
    assert doc["title"] == schemas.AMPLITUDE_SETTING


# -- CSV: the m0r_kgm column ---------------------------------------------------------
def test_csv_gives_back_each_setting_on_its_row(tmp_path):
    rec = _with(AmplitudeSeries(np.array([-0.5, 0.25, 1.0004, 1.5, 1.5, 9.0]),
                                np.array([2.0, 1.0 / 3.0, 1.0, 2.0, 1.5, 1.0])))
    path = tmp_path / "amp.csv"
    write_csv(path, rec)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    assert header[-1] == "m0r_kgm"
    column = [line.split(",")[-1] for line in lines[1:]]
    assert sum(1 for v in column if v) == 4  # two on one row: the later holds; 9 s: past the end
    got = read_csv(path)
    # on the row at or after each change, to the float64
    assert got.amplitude.t_s.tolist() == pytest.approx([0.0, 0.25, 1.001, 1.5], abs=1e-9)
    assert got.amplitude.m0r_kgm.tolist() == [2.0, 1.0 / 3.0, 1.0, 1.5]
    assert not _own(got, "m0r_kgm")


def test_a_csv_without_the_column_has_none(tmp_path):
    path = tmp_path / "none.csv"
    write_csv(path, _with(None))
    assert "m0r_kgm" not in path.read_text().splitlines()[0]
    assert read_csv(path).amplitude is None


def test_a_bad_csv_moment_is_left_out_naming_column_and_time(tmp_path):
    path = tmp_path / "bad.csv"
    write_csv(path, _with(AmplitudeSeries(np.array([0.0, 1.0, 2.0]), np.array([2.0, 5.0, 1.0]))))
    text = path.read_text().replace(",5.0\n", ",-5.0\n").replace(",1.0\n", ",abc\n", 1)
    path.write_text(text)
    got = read_csv(path)
    assert got.amplitude.t_s.tolist() == [0.0]  # the good one beside the bad kept
    assert got.amplitude.m0r_kgm.tolist() == [2.0]
    texts = [(w.t_s, str(w)) for w in _own(got, "m0r_kgm")]
    assert any(t == 1.0 and "left out" in s and "bad.csv" in s for t, s in texts)
    assert any(t == 2.0 and "not a number" in s for t, s in texts)


def _daq_export(tmp_path, moment_column: str):
    """A DAQ export (semicolons, decimal commas, units in brackets) at 200 Hz with
    the setting at 0 s (200 kg cm) and 1.25 s (100.5 kg cm), its machine beside it."""
    rows = [f"Zeit [s];Bandage [m/s^2];Erregerdrehzahl [rpm];{moment_column}"]
    for i in range(400):
        m0r = "200" if i == 0 else "100,5" if i == 250 else ""
        rows.append(f"{i / 200:.3f};{np.sin(i / 3):.4f};1800;".replace(".", ",") + m0r)
    path = tmp_path / "daq.csv"
    path.write_text("\n".join(rows) + "\n")
    write_machine_toml(tmp_path / "daq.machine.toml", Machine.paper())
    return path


@pytest.mark.parametrize("mapped", [False, True])
def test_a_daq_export_with_the_moment_in_kg_cm(tmp_path, mapped):
    column = "Unwucht [kg cm]" if mapped else "m0r [kg cm]"
    path = _daq_export(tmp_path, column)
    table = {"csv": {"time_column": "Zeit [s]"}, "drum_accel": {"column": "Bandage"}}
    if mapped:
        table["amplitude"] = {"column": "Unwucht"}
    got = read_csv(path, input_map=parse_input_table(table, "profile.toml"))
    assert got.amplitude.t_s.tolist() == pytest.approx([0.0, 1.25])
    assert got.amplitude.m0r_kgm.tolist() == pytest.approx([2.0, 1.005])
    assert any(f"amplitude <- column {column!r} (unit kg cm" in p and "x0.01" in p
               for p in got.processing)


def test_a_mapping_scale_wins_over_the_header_unit(tmp_path):
    path = _daq_export(tmp_path, "Unwucht [kg cm]")
    table = {"csv": {"time_column": "Zeit [s]"}, "drum_accel": {"column": "Bandage"},
             "amplitude": {"column": "Unwucht [kg cm]", "scale": "g cm"}}
    got = read_csv(path, input_map=parse_input_table(table, "profile.toml"))
    assert got.amplitude.m0r_kgm.tolist() == pytest.approx([2e-3, 1.005e-3])


def test_the_mapping_knows_the_amplitude_channel_and_its_units():
    from pipeline.errors import InputError

    m = parse_input_table({"amplitude": {"topic": "/maschine/unwucht", "field": "unwucht_kgcm",
                                         "time": "ts_us", "time_unit": "us",
                                         "scale": "kg cm"}}, "p.toml")
    assert m.channels["amplitude"].factor == pytest.approx(0.01)
    with pytest.raises(InputError, match=r"scale = 'kg mm': unknown unit \(known: kg m"):
        parse_input_table({"amplitude": {"column": "U", "scale": "kg mm"}}, "p.toml")
    with pytest.raises(InputError, match="did you mean 'amplitude'"):
        parse_input_table({"amplitud": {"column": "U"}}, "p.toml")
