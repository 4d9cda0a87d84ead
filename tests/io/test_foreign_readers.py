"""Other loggers' files: ROS 2 bags, vendor JSON, DAQ CSV dialects, and the refusals
that name what was found when a file cannot be mapped."""

from __future__ import annotations

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.errors import InputError
from pipeline.io.machine_file import write_machine_toml
from pipeline.model.machine import G_MPS2

from ..foreign_logs import (
    PROFILES,
    write_daq_csv,
    write_ros2,
    write_vendor_json,
)
from .conftest import make_recording

CONTRACT_TOPICS = {"drum_accel": "/drum/accel", "frame_front_accel": "/frame/front/accel",
                   "frame_rear_accel": "/frame/rear/accel"}


@pytest.fixture(scope="module")
def rec():
    return make_recording(duration_s=1.0, markers=False)


def _close(read, truth, tol=1e-6):
    for name, ch in truth.channels.items():
        got = read.channels[name]
        assert got.rate_hz == ch.rate_hz and len(got) == len(ch)
        np.testing.assert_allclose(got.values, ch.values, atol=tol, rtol=0)


def test_ros2_bag_through_its_profile(tmp_path, rec):
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec)
    got = pio.read(p, input_file=PROFILES["ros2_imu"])
    _close(got, rec, tol=1e-4)  # gravity removed (float32 samples)
    np.testing.assert_allclose(got.speed.rpm, rec.speed.rpm)
    assert got.t0_ns == rec.t0_ns
    assert any("input mapping from --input" in s for s in got.processing)
    # std_msgs/msg/Float64 has no stamp: its time is log_time, and a warning says so
    assert any(w.channel == "vibrator_rpm" and "log_time" in w.message for w in got.warnings)


def test_vendor_json_through_its_profile(tmp_path, rec):
    p = tmp_path / "vendor.mcap"
    write_vendor_json(p, rec)
    got = pio.read(p, input_file=PROFILES["vendor_json"])
    _close(got, rec, tol=1e-5)
    assert not got.warnings, [str(w) for w in got.warnings]


def test_ros2_on_contract_topics_names_the_schema_found(tmp_path, rec):
    # the case: /drum/accel is in the file, as sensor_msgs/msg/Imu
    p = tmp_path / "imu_on_contract_topics.mcap"
    write_ros2(p, rec, topics=CONTRACT_TOPICS)
    with pytest.raises(InputError) as err:
        pio.read(p)
    msg = str(err.value)
    assert "no contract data (/drum/accel" in msg
    assert ("/drum/accel: unknown schema 'sensor_msgs/msg/Imu' (expected 'roller.AccelBlock')"
            in msg)
    assert "found /drum/accel (sensor_msgs/msg/Imu, cdr)" in msg
    assert "/vibrator/rpm (std_msgs/msg/Float64, cdr)" in msg


def test_renamed_topics_get_a_closest_match(tmp_path, rec):
    p = tmp_path / "renamed.mcap"
    write_ros2(p, rec)
    with pytest.raises(InputError) as err:
        pio.read(p)
    msg = str(err.value)
    assert "found /imu/drum (sensor_msgs/msg/Imu, cdr)" in msg
    assert "did you mean /imu/drum -> drum_accel, /imu/frame_front -> frame_front_accel" in msg
    assert "/vibrator/rpm -> vibrator_rpm" in msg and "--input FILE" in msg


def test_mapping_in_the_machine_file(tmp_path, rec):
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec, metadata=False)
    beside = tmp_path / "bag.machine.toml"
    write_machine_toml(beside, rec.machine)
    with open(beside, "a") as fh:
        fh.write("\n" + PROFILES["ros2_imu"].read_text())
    got = pio.read(p)
    _close(got, rec, tol=1e-4)
    assert got.machine == rec.machine


def test_a_stamp_the_message_lacks_is_named(tmp_path, rec):
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec)
    profile = tmp_path / "no_log_time.toml"
    profile.write_text(PROFILES["ros2_imu"].read_text().replace('time = "log_time"', ""))
    got = pio.read(p, input_file=profile)
    # the accelerations beside it are kept
    _close(got, rec, tol=1e-4)
    w = [w for w in got.warnings if w.channel == "vibrator_rpm"]
    assert w and "std_msgs/msg/Float64 message(s) on /vibrator/rpm" in w[0].message
    assert "no field 'header'" in w[0].message and 'set time = "log_time"' in w[0].message


def test_unknown_roller_record_key_warns(tmp_path, rec):
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec, extra_metadata={"c2_Ns_per_m": "20000"})
    got = pio.read(p, input_file=PROFILES["ros2_imu"])
    assert got.machine == rec.machine  # the misspelt key does not count
    msgs = [w.message for w in got.warnings]
    assert ("unknown key 'c2_Ns_per_m' in the 'roller' metadata record; did you mean "
            "'c2_ns_per_m'?: ignored") in msgs


def test_daq_csv_through_its_profile(tmp_path, rec):
    p = tmp_path / "daq.csv"
    write_daq_csv(p, rec)
    got = pio.read(p, machine_file="paper", input_file=PROFILES["daq_semicolon"])
    _close(got, rec, tol=2e-6 * G_MPS2)  # 7 decimals of g
    assert got.speed.rpm.size == rec.speed.rpm.size
    layout = next(s for s in got.processing if s.startswith("CSV layout"))
    assert "header row at line 4 (sniffed; 3 line(s) before it skipped)" in layout
    assert "drum_accel <- column 'Bandage [g]' (unit g from the header (x9.80665))" in layout


def test_daq_csv_without_mapping_is_refused_in_the_readers_words(tmp_path, rec):
    p = tmp_path / "daq.csv"
    write_daq_csv(p, rec)
    with pytest.raises(InputError) as err:
        pio.read(p, machine_file="paper")
    msg = str(err.value)
    assert "unknown log format" not in msg
    # the first column is the time by its unit [s]; the accelerometers need the mapping
    assert "no accelerometer column" in msg and "(header: Zeit [s];Bandage [g];" in msg
    assert "delimiter ';' guessed" in msg and "did you mean 'Bandage [g]' -> drum_accel" in msg


def test_contract_names_with_units_in_brackets_are_converted(tmp_path, rec):
    # ';' and decimal commas sniffed, [g] converted, no mapping at all
    t = np.arange(len(rec.channels["drum_accel"])) / 1000.0
    head = "time_s;drum_accel [g];frame_front_accel [g];frame_rear_accel [g];vibrator_rpm"
    rows = [head]
    for i, ti in enumerate(t):
        vals = [f"{rec.channels[n].values[i] / G_MPS2:.7f}" for n in CONTRACT_TOPICS]
        rows.append(";".join([f"{ti:.3f}", *vals, "1500"]).replace(".", ","))
    p = tmp_path / "g.csv"
    p.write_text("\n".join(rows) + "\n")
    got = pio.read(p, machine_file="paper")
    _close(got, rec, tol=2e-6 * G_MPS2)
    layout = next(s for s in got.processing if s.startswith("CSV layout"))
    assert "delimiter ';' (sniffed)" in layout and "decimal separator ',' (sniffed)" in layout


def test_a_mapped_column_that_is_missing_is_named(tmp_path, rec):
    p = tmp_path / "daq.csv"
    write_daq_csv(p, rec)
    profile = tmp_path / "p.toml"
    profile.write_text(PROFILES["daq_semicolon"].read_text().replace("Bandage [g]", "Drum [g]"))
    with pytest.raises(InputError) as err:
        pio.read(p, machine_file="paper", input_file=profile)
    assert "no column 'Drum [g]' for drum_accel, as the mapping says (header: Zeit [s];" in str(
        err.value)


def test_an_unknown_unit_is_named(tmp_path, rec):
    p = tmp_path / "volts.csv"
    p.write_text("time_s,drum_accel_mps2 [V]\n0.0,1.0\n0.001,1.1\n0.002,1.2\n0.003,1.0\n")
    with pytest.raises(InputError, match=r"unit 'V' unknown for drum_accel"):
        pio.read(p, machine_file="paper")


def test_iso_time_column_gives_absolute_time(tmp_path):
    rows = ["Zeitstempel;Bandage [m/s^2]"]
    rows += [f"2026-12-17T09:30:00.{i:03d}Z;{0.5 * i:.1f}".replace(".", ",", 1)
             .replace("T09:30:00,", "T09:30:00.") for i in range(200)]
    p = tmp_path / "iso.csv"
    p.write_text("\n".join(rows) + "\n")
    profile = tmp_path / "p.toml"
    profile.write_text('[input.csv]\ntime_column = "Zeitstempel"\n'
                       '[input.drum_accel]\ncolumn = "Bandage [m/s^2]"\n')
    got = pio.read(p, machine_file="paper", input_file=profile)
    assert got.iso(0.0) == "2026-12-17T09:30:00Z"
    assert got.channels["drum_accel"].rate_hz == 1000.0
    np.testing.assert_allclose(got.channels["drum_accel"].values[:3], [0.0, 0.5, 1.0])


def test_per_sample_rate_and_gaps_come_from_the_stamps():
    from pipeline.io.mcap.per_sample import assemble_samples
    from pipeline.recording import FLAG_DROPPED

    t0 = 1_781_690_000_000_000_000
    t_ns = t0 + np.arange(2000, dtype=np.int64) * 2_000_000  # 500 Hz
    v = np.sin(np.arange(2000) * 0.1)
    keep = np.ones(2000, bool)
    keep[700:750] = False  # 50 messages lost
    order = np.flatnonzero(keep)
    order[[10, 11]] = order[[11, 10]]  # two out of order
    order = np.concatenate([order, order[[500]]])  # one repeated
    warned = []
    a = assemble_samples("drum_accel", t_ns[order], v[order],
                         lambda msg, t: warned.append((msg, t)))
    assert a.rate_hz == 500.0 and a.origin_ns == t0 and a.values.size == 2000
    assert np.all(a.flags[700:750] == FLAG_DROPPED) and not a.flags[:700].any()
    np.testing.assert_allclose(a.values[keep], v[keep], rtol=1e-6, atol=1e-6)
    words = " | ".join(m for m, _ in warned)
    assert "50 sample(s) missing (gaps in the stamps)" in words
    assert "out of stamp order" in words and "1 repeated sample(s)" in words
    (gap_t,) = [t for m, t in warned if "gaps in the stamps" in m]
    assert gap_t == t0 + 700 * 2_000_000  # the warning says where the gap starts


def test_a_mapped_pass_number_gives_markers(tmp_path):
    from pipeline.io.mcap.mapped import pass_events

    t = np.arange(6, dtype=np.int64) * 10
    assert pass_events(t, np.array([0, 1, 1, 0, 2, 2.0])) == [
        (10, 1, "start"), (30, 1, "end"), (40, 2, "start")]
    rows = ["Zeit [s];Bandage [g];Durchgang"]
    rows += [f"{i / 1000:.3f};0,01;{1 if 100 <= i < 300 else 0}".replace(".", ",", 1)
             for i in range(400)]
    p = tmp_path / "passes.csv"
    p.write_text("\n".join(rows) + "\n")
    profile = tmp_path / "p.toml"
    profile.write_text('[input.csv]\ntime_column = "Zeit [s]"\n'
                       '[input.drum_accel]\ncolumn = "Bandage [g]"\n'
                       '[input.pass]\ncolumn = "Durchgang"\n')
    got = pio.read(p, machine_file="paper", input_file=profile)
    assert [(round(m.t_s, 3), m.pass_no, m.event) for m in got.pass_markers] == [
        (0.1, 1, "start"), (0.3, 1, "end")]


def test_a_mapped_topic_not_in_the_file_gets_the_closest(tmp_path, rec):
    p = tmp_path / "bag.mcap"
    write_ros2(p, rec, topics={"drum_accel": "/imu/drum_z"})
    profile = tmp_path / "p.toml"
    profile.write_text('[input.drum_accel]\ntopic = "/imu/drum"\nfield = "linear_acceleration.z"\n'
                       '[input.vibrator_rpm]\ntopic = "/vibrator/rpm_x"\nfield = "data"\n'
                       'time = "log_time"\n')
    with pytest.raises(InputError) as err:
        pio.read(p, input_file=profile)
    msg = str(err.value)
    assert msg.startswith("bag.mcap: no contract data (/imu/drum, /vibrator/rpm_x")
    assert "did you mean /imu/drum_z -> drum_accel, /vibrator/rpm -> vibrator_rpm?" in msg


def test_stamp_structs_of_other_loggers():
    from types import SimpleNamespace

    from pipeline.io.mcap.per_sample import stamp_ns

    ns = 1_781_690_000_123_456_789
    sec, frac = divmod(ns, 10**9)
    assert stamp_ns({"sec": sec, "nanosec": frac}, "ns") == ns  # ROS 2
    assert stamp_ns({"sec": sec, "nsec": frac}, "ns") == ns  # Foxglove JSON
    assert stamp_ns(SimpleNamespace(seconds=sec, nanos=frac), "ns") == ns  # protobuf Timestamp
    assert stamp_ns(ns // 1000, "us") == ns // 1000 * 1000
    assert stamp_ns(ns, "ns") == ns


def test_a_units_row_under_the_header(tmp_path, rec):
    # DAQ exports often put the units in a row of their own under the names
    rows = ["Zeit;Bandage;Drehzahl", "s;g;1/min"]
    drum = rec.channels["drum_accel"].values
    rows += [f"{i / 1000:.3f};{drum[i] / G_MPS2:.7f};1500".replace(".", ",") for i in range(400)]
    p = tmp_path / "units_row.csv"
    p.write_text("\n".join(rows) + "\n")
    profile = tmp_path / "p.toml"
    profile.write_text('[input.csv]\ntime_column = "Zeit"\n[input.drum_accel]\ncolumn = "Bandage"\n'
                       '[input.vibrator_rpm]\ncolumn = "Drehzahl"\n')
    got = pio.read(p, machine_file="paper", input_file=profile)
    np.testing.assert_allclose(got.channels["drum_accel"].values, drum[:400], atol=2e-6 * G_MPS2)
    layout = next(s for s in got.processing if s.startswith("CSV layout"))
    assert "units row at line 2 (sniffed)" in layout and "unit g from the header" in layout


def test_a_mapped_export_under_another_suffix(tmp_path, rec):
    p = tmp_path / "export.txt"
    write_daq_csv(p, rec)
    with pytest.raises(InputError, match="unknown log format"):
        pio.read(p, machine_file="paper")
    got = pio.read(p, machine_file="paper", input_file=PROFILES["daq_semicolon"])
    _close(got, rec, tol=2e-6 * G_MPS2)


def test_a_csv_mapping_leaves_a_contract_mcap_as_it_is(tmp_path, rec):
    from pipeline.io.mcap.writer import write_mcap

    p = tmp_path / "contract.mcap"
    write_mcap(p, rec)
    got = pio.read(p, input_file=PROFILES["daq_semicolon"])
    _close(got, rec, tol=0.0)


def test_an_mcap_mapping_leaves_a_contract_csv_as_it_is(tmp_path, rec):
    from pipeline.io.csv.writer import write_csv

    p = tmp_path / "contract.csv"
    write_csv(p, rec, machine_file=False)
    plain = pio.read(p, machine_file="paper")
    got = pio.read(p, machine_file="paper", input_file=PROFILES["ros2_imu"])
    for name, ch in plain.channels.items():
        np.testing.assert_array_equal(got.channels[name].values, ch.values)  # no gravity removed
