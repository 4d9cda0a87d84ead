"""The eccentric's phase pulse through the writers and readers (contract v2
``/vibrator/phase``, CSV ``phase_pulse``): the simulator's pulse instants back
as written, bad pulses named by file, channel and time without losing the good."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import pipeline.io as pio
from pipeline.io.csv.reader import read as read_csv
from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.reader import read as read_mcap
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.recording import PHASE_TOPIC
from pipeline.simulate import PassSpec, SensorSpec, simulate_run

from ..foreign_logs import PROFILES, VENDOR_PULSE_TOPIC, write_vendor_json

T0_NS = 1_780_300_800_000_000_000


@pytest.fixture(scope="module")
def sim():
    m = Machine(**{**Machine.paper().__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4,
                   "phase_ref_rad": np.pi / 2})
    spec = PassSpec(2e7, 0.15, 264.0, idle_before_s=0.5, run_up_s=1.0, steady_s=2.0,
                    run_down_s=1.0)
    return simulate_run(m, [spec], SensorSpec(phase_pulse=True, phase_pulse_jitter_s=1e-5),
                        seed=7, t0_ns=T0_NS, tail_idle_s=0.5)


def _logged(rec, truth) -> np.ndarray:
    t = np.asarray(truth["phase_pulse"]["logged_t_s"])
    assert np.array_equal(t, rec.phase_pulse_t_s)
    return t


def _read_mcap(path, rec_written):
    got = read_mcap(path)
    # the reader's time zero is its first sample; the simulator's is t0_ns
    return got, got.phase_pulse_t_s + (got.t0_ns - rec_written.t0_ns) / 1e9


@pytest.mark.parametrize("encoding", ["json", "protobuf"])
def test_mcap_gives_back_every_pulse_to_the_nanosecond(tmp_path, sim, encoding):
    rec, truth = sim
    want = _logged(rec, truth)
    # one pulse per revolution: as many as theta passes phase_ref_rad + 2 pi k
    theta = np.asarray(truth["phase_pulse"]["theta_rad"])
    revolutions = np.floor((theta[-1] - np.pi / 2) / (2 * np.pi)) + 1
    assert want.size == revolutions
    path = tmp_path / f"pulse_{encoding}.mcap"
    write_mcap(path, rec, encoding=encoding)
    got, t = _read_mcap(path, rec)
    assert t.size == want.size
    assert np.max(np.abs(t - want)) <= 1e-9
    assert not [w for w in got.warnings if w.channel == PHASE_TOPIC]


def test_a_log_without_the_pulse_reads_none(tmp_path, sim):
    rec, _ = sim
    path = tmp_path / "no_pulse.mcap"
    write_mcap(path, dataclasses.replace(rec, phase_pulse_t_s=None))
    assert read_mcap(path).phase_pulse_t_s is None


def test_csv_pulse_is_good_to_half_a_sample(tmp_path, sim):
    rec, truth = sim
    want = _logged(rec, truth)
    path = tmp_path / "pulse.csv"
    write_csv(path, rec)
    header = path.read_text().splitlines()[0].split(",")
    assert header[-1] == "phase_pulse"
    got = read_csv(path)
    rate = rec.channels["drum_accel"].rate_hz
    assert got.phase_pulse_t_s.size == want.size
    err = got.phase_pulse_t_s - want
    assert np.max(np.abs(err)) <= 0.5 / rate + 1e-9
    assert np.std(err) > 0.2 / rate  # the rounding is there: uniform, std 0.29 samples


def _bad_pulses(good: np.ndarray) -> tuple[np.ndarray, dict]:
    """The good pulses with faults put in: a repeat, a bounce, two swapped, one
    missing, and a zero stamp."""
    t = good.copy()
    mid = t.size // 2
    faults = {"duplicate": t[mid - 20], "bounce": t[mid - 10] + 2e-4, "swap": t[mid + 5],
              "gap": t[mid + 15]}
    t = np.delete(t, mid + 15)           # a missed pulse
    t[[mid + 5, mid + 6]] = t[[mid + 6, mid + 5]]   # out of order
    t = np.insert(t, mid - 10 + 1, faults["bounce"])
    t = np.insert(t, mid - 20 + 1, faults["duplicate"])
    return t, faults


def test_bad_pulses_are_named_and_the_good_ones_kept(tmp_path, sim):
    rec, truth = sim
    good = _logged(rec, truth)
    bad, faults = _bad_pulses(good)
    stray = np.append(bad, -rec.t0_ns / 1e9)  # a pulse stamped 0 ns: the epoch
    path = tmp_path / "bad_pulses.mcap"
    write_mcap(path, dataclasses.replace(rec, phase_pulse_t_s=stray), encoding="protobuf")
    got, t = _read_mcap(path, rec)
    kept = np.delete(good, good.size // 2 + 15)
    assert t.size == kept.size and np.max(np.abs(t - kept)) <= 1e-9
    shift = (got.t0_ns - rec.t0_ns) / 1e9
    ws = [w for w in got.warnings if w.channel == PHASE_TOPIC]
    assert len(ws) == 4 and all(w.file == "bad_pulses.mcap" for w in ws)

    def one(words: str):
        (w,) = [w for w in ws if words in w.message]
        return w

    assert one("outside the file's data").t_s is not None  # the zero stamp, left out
    assert one("out of time order").t_s + shift == pytest.approx(faults["swap"], abs=1e-6)
    dup = one("duplicate")
    assert "2 duplicate" in dup.message  # the repeat and the bounce
    assert dup.t_s + shift == pytest.approx(faults["duplicate"], abs=1e-6)
    gap = one("gap")
    assert "1 pulse(s) missed" in gap.message
    assert gap.t_s + shift == pytest.approx(good[good.size // 2 + 14], abs=1e-6)


def test_csv_bad_pulse_values_are_named(tmp_path, sim):
    rec, _ = sim
    path = tmp_path / "odd.csv"
    write_csv(path, rec)
    lines = path.read_text().splitlines()
    row = next(i for i, ln in enumerate(lines) if ln.endswith(",1") and i > 1500)
    lines[row] = lines[row][:-1] + "2"
    path.write_text("\n".join(lines) + "\n")
    got = read_csv(path)
    w = next(w for w in got.warnings if w.channel == "phase_pulse")
    assert "neither 0 nor 1" in w.message and w.file == "odd.csv"
    assert w.t_s == pytest.approx(float(lines[row].split(",")[0]) - 0.0, abs=1e-9)
    assert got.phase_pulse_t_s.size == rec.phase_pulse_t_s.size  # still read as the pulse


def test_a_foreign_pulse_topic_maps_onto_the_phase_pulse(tmp_path, sim):
    rec, truth = sim
    path = tmp_path / "vendor.mcap"
    write_vendor_json(path, rec)
    profile = tmp_path / "vendor_with_mark.toml"
    profile.write_text(PROFILES["vendor_json"].read_text()
                       + f'\n[input.phase_pulse]\ntopic = "{VENDOR_PULSE_TOPIC}"\n'
                       'field = "kontakt"\ntime = "ts_us"\ntime_unit = "us"\n')
    got = pio.read(path, input_file=profile)
    want = _logged(rec, truth)
    t = got.phase_pulse_t_s + (got.t0_ns - rec.t0_ns) / 1e9
    # the vendor truncates to whole microseconds, the pulses and the first sample that
    # sets time zero alike: up to 2 us; its opening edges (kontakt 0) are not pulses
    assert t.size == want.size and np.max(np.abs(t - want)) <= 2e-6


def test_a_foreign_pulse_column_maps_onto_the_phase_pulse(tmp_path, sim):
    rec, _ = sim
    path = tmp_path / "daq.csv"
    write_csv(path, rec)
    text = path.read_text().replace(",phase_pulse\n", ",Nullimpuls\n", 1)
    path.write_text(text)
    assert read_csv(path).phase_pulse_t_s is None  # an unknown column is ignored
    machine = tmp_path / "daq.machine.toml"
    machine.write_text(machine.read_text() + '\n[input.phase_pulse]\ncolumn = "Nullimpuls"\n')
    got = pio.read(path)
    assert got.phase_pulse_t_s.size == rec.phase_pulse_t_s.size
