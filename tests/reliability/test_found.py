"""Regression tests for what fuzzing and the property tests found, each reduced to
a small input built here (the fuzzers' crash files are not kept)."""

from __future__ import annotations

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.errors import InputError
from pipeline.io.assemble import BlockLog, assemble_channel
from pipeline.io.machine_file import machine_toml_text
from pipeline.model import Machine
from pipeline.recording import FLAG_DROPPED

from . import corpus as cp
from .checks import read_ok, warning

HEADER = "time_s,drum_accel_mps2,frame_front_accel_mps2,frame_rear_accel_mps2,vibrator_rpm"


def csv_file(folder, text: str | bytes, name: str = "log.csv"):
    path = folder / name
    path.write_bytes(text.encode() if isinstance(text, str) else text)
    (folder / (path.stem + ".machine.toml")).write_text(machine_toml_text(Machine.paper()))
    return path


# -- fuzz_mcap: a cut log whose channels lie far apart in time -----------------------------
def _far_rear(bounded, tmp_path, seq_offset: int):
    # The fuzzer's file: one channel timed 164 years after the others, then a cut.
    # Padding the others "to the cut" asked for terabytes (MemoryError).
    msgs = cp.contract_messages()
    for m in msgs:
        if m[0] == "/frame/rear/accel":
            m[1] = {**m[1], "t0_ns": m[1]["t0_ns"] + 5_188_146_770 * 10**9,
                    "seq": m[1]["seq"] + seq_offset}
    path = cp.write_raw(tmp_path / "far.mcap", msgs, summary=False)
    data = path.read_bytes()
    path.write_bytes(data[:int(0.6 * len(data))])
    return read_ok(bounded(pio.read, path), path)


def test_cut_log_with_a_channel_far_off_is_not_padded_to_it(bounded, tmp_path):
    # its counter does not run with the others': it cannot be placed by it
    rec = _far_rear(bounded, tmp_path, seq_offset=10**6)
    assert rec.complete_until_s is not None
    warning(rec, "frame_rear_accel", "clock reads 2189-", "does not run with theirs")
    for name in ("drum_accel", "frame_front_accel"):
        w = warning(rec, name, "before the others: not padded to the cut")
        assert w.t_s == pytest.approx(rec.channels[name].t_end_s)
        assert len(rec.channels[name]) < cp.N_SAMPLES  # as read, nothing added
    assert sum(len(c) for c in rec.channels.values()) < 3 * cp.N_SAMPLES


def test_channel_far_off_with_the_others_counter_is_placed_by_it(bounded, tmp_path):
    rec = _far_rear(bounded, tmp_path, seq_offset=0)
    warning(rec, "frame_rear_accel", "clock reads 2189-", "placed by that counter")
    rear, drum = rec.channels["frame_rear_accel"], rec.channels["drum_accel"]
    assert rear.t0_s == drum.t0_s == 0.0
    n = min(len(rear), len(drum)) - 50
    ref = cp.synthetic().channels["frame_rear_accel"]
    ok = rear.flags[:n] == 0
    assert ok.mean() > 0.9
    assert np.array_equal(rear.values[:n][ok], ref.values[:n][ok])
    assert sum(len(c) for c in rec.channels.values()) < 3 * cp.N_SAMPLES


# -- fuzz_csv ---------------------------------------------------------------------------------
@pytest.mark.parametrize("extra", [",9", ",9,9"], ids=["one-more", "two-more"])
def test_rows_with_more_fields_than_the_header(bounded, tmp_path, extra):
    # With a column the contract does not name in the header, pandas made the extra
    # leading fields the row index: int(tuple) TypeError (two more), or the whole
    # file refused as "not a readable CSV export" (one more).
    header = "time_s,drum_accel_mps2,frame_front_accel_mps2,comment,vibrator_rpm"
    rows = [header] + [f"{i / 200:.3f},{i}.5,1,2,{extra}" for i in range(20)]
    rows[3] = "0.015,text,1,2"  # and a bad number, whose row is then reported
    path = csv_file(tmp_path, "\n".join(rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    assert warning(rec, "drum_accel_mps2", "data row 3", "'text'").t_s == pytest.approx(0.015)
    assert len(rec.channels["drum_accel"]) == 20


def test_time_so_large_the_grid_index_overflows(bounded, tmp_path):
    # time_s = 3.3e124 made the int64 grid index wrap to -2**63: IndexError.
    rows = [HEADER, "0.000,1,2,3,", "0.005,1,2,3,", "0.010,1,2,3,", "3.3e124,1,2,3,"]
    path = csv_file(tmp_path, "\n".join(rows) + "\n")
    out = bounded(pio.read, path)
    assert out.project_error and "log.csv: time_s" in out.error_text, out
    assert "jumps by 3.3e+124 s" in out.error_text and "t=0.010 s" in out.error_text


# -- the property tests ---------------------------------------------------------------------
def test_last_row_cut_short_is_dropped(bounded, tmp_path):
    # A file cut inside its last row: "-1.607" cut to "-1.6" must not become a sample.
    drum_text = [f"{-1.607 - i:.3f}" for i in range(10)]
    rows = [HEADER] + [f"{i / 200:.3f},{d},{i},{-i},1500" for i, d in enumerate(drum_text)]
    text = "\n".join(rows) + "\n"
    path = csv_file(tmp_path, text[:text.rindex(drum_text[-1]) + 4])
    rec = read_ok(bounded(pio.read, path), path)
    w = warning(rec, "time_s", "no line break", "dropped")
    assert w.t_s == pytest.approx(0.045)
    drum = rec.channels["drum_accel"]
    assert len(drum) == 9
    assert np.array_equal(drum.values, np.array(drum_text[:9], dtype=np.float32))
    # The same file ended properly loses nothing.
    rec = read_ok(bounded(pio.read, csv_file(tmp_path, text, "whole.csv")), tmp_path / "whole.csv")
    assert len(rec.channels["drum_accel"]) == 10 and not rec.warnings


def test_period_of_three_rows_with_a_gap(bounded, tmp_path):
    # Steps of 5 and 10 ms: their mean (7.5 ms) put a sample at a time never written.
    rows = [HEADER, "0.005,1,1,1,", "0.010,2,2,2,", "0.020,4,4,4,"]
    path = csv_file(tmp_path, "\n".join(rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    drum = rec.channels["drum_accel"]
    assert drum.rate_hz == 200.0
    assert np.array_equal(drum.flags == 0, [True, True, False, True])
    assert np.array_equal(drum.values[drum.flags == 0], [1, 2, 4])


def test_period_of_a_high_rate_with_microsecond_times(bounded, tmp_path):
    # 4576 Hz written with 6 decimals: one step is off by up to 0.5 %, which over a
    # few hundred rows misplaced rows and gave 4571 Hz.
    rate = 4576.0
    t = np.arange(2000) / rate
    # values whose peaks do not repeat exactly (a sawtooth's would read as a rail)
    rows = [HEADER] + [f"{x:.6f},{np.sin(0.7 * i):.6f},{i % 5},{i % 3}," for i, x in enumerate(t)]
    path = csv_file(tmp_path, "\n".join(rows) + "\n")
    rec = read_ok(bounded(pio.read, path), path)
    drum = rec.channels["drum_accel"]
    assert drum.rate_hz == pytest.approx(rate, rel=1e-6)
    assert len(drum) == 2000 and not drum.flags.any()
    assert np.allclose(drum.values, np.round(np.sin(0.7 * np.arange(2000)), 6), atol=1e-6)


def _log(blocks, rate=200.0, t0=1_750_000_000_000_012_345):
    """BlockLog from (seq, n_samples, first sample index) with values = sample index."""
    log = BlockLog()
    for seq, n, i0 in blocks:
        log.add(t0 + round(i0 * 1e9 / rate), rate, seq, np.arange(i0, i0 + n, dtype=np.float32))
    return log


@pytest.mark.parametrize("blocks", [
    [(0, 2, 0), (1, 1, 2)],  # unequal lengths: the origin was "repaired" by 256 ns-rounded
    [(0, 4, 0), (2, 1, 8)],  # median length 2 of [4, 1]: the last block misplaced
    [(0, 4, 0), (1, 4, 4), (3, 1, 12)],
], ids=["unequal", "short-last-after-gap", "three"])
def test_blocks_of_unequal_length_keep_their_times(blocks):
    issues = []
    a = assemble_channel("drum_accel", _log(blocks), lambda m, t: issues.append(m))
    assert a.origin_ns == 1_750_000_000_000_012_345
    ok = a.flags == 0
    # Each value is its sample index: at its written time when it sits at that index.
    assert np.array_equal(a.values[ok], np.flatnonzero(ok))
    assert ok.sum() == sum(n for _, n, _ in blocks)
    assert np.all(a.flags[~ok] == FLAG_DROPPED)
    assert not any("repaired" in m for m in issues), issues


def test_csv_errors_never_index_past_the_rows(tmp_path):
    # The cut-row drop runs before rows are reported by number.
    rows = [HEADER, "0.000,1,1,1,", "0.005,x,1,1,"]
    path = csv_file(tmp_path, "\n".join(rows))  # no final line break: the 'x' row goes
    with pytest.raises(InputError, match="time_s does not advance"):
        pio.read(path)


@pytest.mark.parametrize("rate", [1.78e-300, 1e-3, 1e300], ids=["denormal", "millihertz",
                                                                 "beyond-ns"])
def test_rates_that_cannot_be_timed_in_ns(bounded, tmp_path, rate):
    # fuzz_mcap: rate_hz 1.78e-300 made the sample period infinite and the grid
    # origin NaN (ValueError: cannot convert float NaN to integer).
    msgs = [m for m in cp.contract_messages() if m[0] != "/drum/accel"]
    for seq in range(3):
        t0 = cp.T0_NS + seq * 100_000_000
        msgs.append(["/drum/accel", cp.accel_payload(t0, rate, [1.0, 2.0, 3.0], seq), t0])
    path = cp.write_raw(tmp_path / "rate.mcap", sorted(msgs, key=lambda m: m[2]))
    rec = read_ok(bounded(pio.read, path), path)
    warning(rec, "drum_accel", "3 block(s) with a sample rate", "outside 1 to 1e+09 Hz")
    assert "drum_accel" not in rec.channels
    assert len(rec.channels["frame_front_accel"]) == cp.N_SAMPLES  # the rest is whole


# -- fuzz_machine_toml (value-range cases) -----------------------------------------------------
def test_huge_m23_is_an_error_not_an_overflow():
    # m23 = 1e300: m23**2 raised OverflowError inside the positive-definiteness check
    from pipeline.model import MachineError

    values = {**Machine.paper().to_mapping(), "m23_kgm": "1e300", "m3_kgm2": "1e300"}
    with pytest.raises(MachineError) as err:
        Machine.from_mapping(values, where="log.machine.toml")
    assert err.value.key == "m23_kgm"
    assert "chassis mass" in str(err.value) and "positive definite" in str(err.value)
