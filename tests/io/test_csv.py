"""The contract's CSV export: writer and reader."""

from __future__ import annotations

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.errors import InputError
from pipeline.io.csv.reader import read as read_csv
from pipeline.io.csv.writer import HEADER, write_csv
from pipeline.io.input_map import parse_input_table
from pipeline.io.machine_file import write_machine_toml
from pipeline.model import Machine
from pipeline.recording import FLAG_CLIPPED, FLAG_DROPPED, FLAG_NAN, PassMarker

from .conftest import make_recording, same_values

GOOD_HEADER = ",".join(HEADER)


def test_round_trip(tmp_path):
    rec = make_recording(nan_at=(3, 1500), dropped=((200, 300),))
    path = tmp_path / "run.csv"
    write_csv(path, rec)
    assert (tmp_path / "run.machine.toml").is_file()
    back = pio.read(path)
    assert back.format == "csv" and back.t0_ns == 0
    assert back.machine == rec.machine
    assert "beside the log" in back.machine_source
    for name, ch in rec.channels.items():
        got = back.channels[name]
        assert got.rate_hz == ch.rate_hz and got.t0_s == 0.0 and len(got) == len(ch)
        assert same_values(got.values, ch.values)
        # A CSV export cannot tell a dropped sample from a NaN: both are empty fields.
        assert got.count(FLAG_NAN) == 2 + 100 and got.count(FLAG_DROPPED) == 0
        assert np.array_equal(got.flags != 0, ch.flags != 0)
    # Pickup samples fall on rows (1 ms grid): times exact to half a row.
    assert back.speed.t_s.size == rec.speed.t_s.size
    assert np.allclose(back.speed.t_s, rec.speed.t_s, atol=0.5e-3 + 1e-12)
    assert np.array_equal(back.speed.rpm, rec.speed.rpm)
    assert [(m.pass_no, m.event) for m in back.pass_markers] == [
        (1, "start"), (1, "end"), (2, "start")]
    assert np.allclose([m.t_s for m in back.pass_markers], [0.5, 1.5, 2.0], atol=1e-9)


def test_rpm_blanks_are_gaps_not_zeros(tmp_path):
    text = GOOD_HEADER + "\n" + "\n".join(
        f"{i / 1000:.3f},1.0,2.0,3.0,{'1500' if i % 10 == 0 else ''}" for i in range(100))
    path = tmp_path / "blank.csv"
    path.write_text(text + "\n")
    rec = pio.read(path, machine_file="paper")
    assert rec.speed.t_s.size == 10
    assert np.array_equal(rec.speed.rpm, np.full(10, 1500.0))
    assert np.allclose(rec.speed.t_s, np.arange(10) * 0.01)
    assert rec.pass_markers == []


def _sample_text(n=50, newline="\n"):
    rows = [GOOD_HEADER + ",pass"]
    for i in range(n):
        p = 1 if 10 <= i < 30 else 0
        rows.append(f"{i * 0.002:.3f},{np.sin(i):.6f},{i},{-i},{'900' if i % 5 == 0 else ''},{p}")
    return newline.join(rows) + newline


@pytest.mark.parametrize("bom,newline", [(False, "\r\n"), (True, "\n"), (True, "\r\n")])
def test_bom_and_windows_line_ends(tmp_path, bom, newline):
    path = tmp_path / "win.csv"
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + _sample_text(newline=newline).encode())
    rec = pio.read(path, machine_file="paper")
    assert rec.channels["frame_front_accel"].rate_hz == 500.0
    assert np.array_equal(rec.channels["frame_front_accel"].values, np.arange(50, dtype=np.float32))
    assert rec.speed.t_s.size == 10
    assert [(m.t_s, m.pass_no, m.event) for m in rec.pass_markers] == [
        (pytest.approx(0.02), 1, "start"), (pytest.approx(0.06), 1, "end")]
    assert not rec.warnings


def test_text_in_number_column_is_masked_and_named(tmp_path):
    text = _sample_text().replace("\n0.010,", "\n0.010,oops", 1)
    lines = text.splitlines()
    lines[6] = "0.010,oops,5,-5,900,0"
    path = tmp_path / "text.csv"
    path.write_text("\n".join(lines) + "\n")
    rec = pio.read(path, machine_file="paper")
    drum = rec.channels["drum_accel"]
    assert drum.count(FLAG_NAN) == 1 and np.isnan(drum.values[5])
    msg = " | ".join(str(w) for w in rec.warnings)
    assert "drum_accel_mps2" in msg and "'oops'" in msg and "row 6" in msg


def test_unsorted_and_missing_and_repeated_rows(tmp_path):
    lines = _sample_text().splitlines()
    header, rows = lines[0], lines[1:]
    rows[3], rows[4] = rows[4], rows[3]   # out of order
    del rows[20]                          # a missing sample
    rows.insert(8, rows[7])               # a repeated row
    path = tmp_path / "messy.csv"
    path.write_text("\n".join([header, *rows]) + "\n")
    rec = pio.read(path, machine_file="paper")
    front = rec.channels["frame_front_accel"]
    assert len(front) == 50
    assert front.count(FLAG_DROPPED) == 1 and np.isnan(front.values[20])
    ok = front.flags == 0
    assert np.array_equal(front.values[ok], np.flatnonzero(ok).astype(np.float32))
    msg = " | ".join(str(w) for w in rec.warnings)
    assert "out of time order" in msg and "repeated row" in msg and "missing row" in msg


def test_missing_columns(tmp_path):
    path = tmp_path / "partial.csv"
    path.write_text("time_s,drum_accel_mps2\n0.0,1\n0.001,2\n0.002,3\n")
    rec = pio.read(path, machine_file="paper")
    assert list(rec.channels) == ["drum_accel"] and rec.speed is None
    msg = " | ".join(str(w) for w in rec.warnings)
    assert "frame_front_accel_mps2" in msg and "vibrator_rpm" in msg
    path.write_text("time_s,vibrator_rpm\n0.0,1\n")
    with pytest.raises(InputError, match="no accelerometer column"):
        pio.read(path, machine_file="paper")


def test_clipping_found_in_csv(tmp_path):
    rec = make_recording(duration_s=1.0)
    v = rec.channels["drum_accel"].values
    v[100:110] = 20.0
    v[400:403] = -20.0
    path = tmp_path / "clip.csv"
    write_csv(path, rec)
    back = pio.read(path)
    assert back.channels["drum_accel"].count(FLAG_CLIPPED) == 13


def test_no_machine_is_an_input_error(tmp_path):
    path = tmp_path / "alone.csv"
    write_csv(path, make_recording(), machine_file=False)
    with pytest.raises(InputError, match="no machine parameters"):
        pio.read(path)
    rec = pio.read(path, machine_file="paper")
    assert rec.machine == Machine.paper()


def test_writer_rejects_mixed_rates(tmp_path):
    with pytest.raises(ValueError, match="one sample rate"):
        write_csv(tmp_path / "x.csv", make_recording(rates_hz=(1000.0, 500.0, 500.0)))
    assert not list(tmp_path.iterdir())


def test_writer_header_and_empty_fields(tmp_path):
    rec = make_recording(duration_s=0.1, nan_at=(2,), markers=False)
    path = tmp_path / "h.csv"
    write_csv(path, rec)
    lines = path.read_text().splitlines()
    assert lines[0] == GOOD_HEADER
    assert lines[3].split(",")[1:4] == ["", "", ""]
    assert len(lines) == 1 + 100


def test_marker_without_end_runs_to_the_end(tmp_path):
    rec = make_recording(duration_s=1.0, markers=False)
    rec.pass_markers = [PassMarker(0.25, 1, "start")]
    path = tmp_path / "open.csv"
    write_csv(path, rec)
    back = pio.read(path)
    assert [(m.pass_no, m.event) for m in back.pass_markers] == [(1, "start")]
    assert back.pass_markers[0].t_s == pytest.approx(0.25)


@pytest.mark.parametrize("rate_hz", [200.0, 1024.0, 3000.0])
def test_round_trip_rates_that_do_not_print_exactly(tmp_path, rate_hz):
    rec = make_recording(duration_s=1.0, rates_hz=(rate_hz,) * 3, markers=False)
    path = tmp_path / "r.csv"
    write_csv(path, rec)
    back = pio.read(path)
    for name, ch in rec.channels.items():
        assert back.channels[name].rate_hz == rate_hz
        assert same_values(back.channels[name].values, ch.values)
    assert not back.warnings


# -- a DAQ export's time column found by its unit --------------------------------
def _daq(tmp_path, header: str, scale_s: float = 1.0):
    rows = [header]
    for i in range(300):
        rows.append(f"{i / 500 / scale_s:g};{np.sin(i / 4):.5f};{'1800' if i % 10 == 0 else ''}")
    p = tmp_path / "daq.csv"
    p.write_text("\n".join(rows) + "\n")
    write_machine_toml(tmp_path / "daq.machine.toml", Machine.paper())
    return p


@pytest.mark.parametrize(("time_header", "scale_s"), [("Zeit [s]", 1.0), ("Temps [ms]", 1e-3)])
def test_the_first_column_in_a_time_unit_is_the_time_unnamed(tmp_path, time_header, scale_s):
    p = _daq(tmp_path, f"{time_header};drum_accel [m/s^2];vibrator_rpm [rpm]", scale_s)
    rec = read_csv(p)  # no mapping names the time column
    assert rec.channels["drum_accel"].rate_hz == pytest.approx(500.0)
    assert len(rec.channels["drum_accel"]) == 300
    assert rec.speed.t_s[:2].tolist() == pytest.approx([0.0, 0.02])
    layout = next(s for s in rec.processing if s.startswith("CSV layout"))
    assert f"time column {time_header!r} sniffed" in layout


def test_the_first_column_is_the_time_with_a_mapping_of_the_channels_only(tmp_path):
    p = _daq(tmp_path, "Zeit [s];Bandage [m/s^2];Drehzahl [1/min]")
    mapping = parse_input_table({"drum_accel": {"column": "Bandage"},
                                 "vibrator_rpm": {"column": "Drehzahl"}}, "p.toml")
    rec = read_csv(p, input_map=mapping)
    assert rec.channels["drum_accel"].rate_hz == pytest.approx(500.0)


def test_a_later_column_in_seconds_is_not_taken_for_the_time(tmp_path):
    from pipeline.errors import InputError
    p = _daq(tmp_path, "drum_accel [m/s^2];Dauer [s];vibrator_rpm")
    with pytest.raises(InputError, match="no 'time_s' column"):
        read_csv(p)
