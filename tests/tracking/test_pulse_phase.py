"""The tracker with the eccentric's phase pulse, against the simulator's true
shaft angle: MCAP pulses timed to 10 us, a CSV column at 1 kHz, the declared
delay and reference angle, missed pulses. Figures print with ``pytest -s``."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline import io, segment
from pipeline.io.csv.writer import write_csv
from pipeline.io.mcap.writer import write_mcap
from pipeline.model import Machine
from pipeline.simulate import PassSpec, SensorSpec, simulate_run
from pipeline.tracking import track_excitation

T0_NS = 1_780_300_800_000_000_000
JITTER_S = 1e-5
DELAY_S = 3e-4
REF_RAD = np.pi / 2


def _machine(**kw) -> Machine:
    base = {**Machine.paper().__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4,
            "phase_ref_rad": REF_RAD, "phase_pulse_delay_s": DELAY_S}
    return Machine(**{**base, **kw})


def _simulate(omega_op: float = 264.0, wander: float = 0.003, seed: int = 21):
    spec = PassSpec(2e7, 0.15, omega_op, idle_before_s=2.0, run_up_s=3.0, steady_s=8.0,
                    run_down_s=3.0, wander_frac=wander)
    return simulate_run(_machine(), [spec], SensorSpec(phase_pulse=True,
                                                       phase_pulse_jitter_s=JITTER_S),
                        seed=seed, t0_ns=T0_NS)


@pytest.fixture(scope="module")
def sim():
    return _simulate()


def _read(tmp_path, rec, fmt: str):
    path = tmp_path / f"pulse.{fmt}"
    (write_mcap if fmt == "mcap" else write_csv)(path, rec)
    got = io.read(str(path))
    # the MCAP reader's time zero is its first sample; a CSV's first row is 0
    shift = (got.t0_ns - rec.t0_ns) / 1e9 if fmt == "mcap" else 0.0
    return got, shift


def _phase_error(rec, truth, shift, part="steady_s", machine=None):
    """Tracked minus true shaft angle (rad, wrapped) at the truth's 10 ms grid
    inside the pass's ``part``, 0.5 s clear of its ends; and the Excitation."""
    if machine is not None:
        rec = dataclasses.replace(rec, machine=machine)
    (ex,) = track_excitation(rec, segment.split_passes(rec))
    tp = truth["phase_pulse"]
    t, theta = np.asarray(tp["theta_t_s"]), np.asarray(tp["theta_rad"])
    a, b = truth["passes"][0][part]
    sel = (t > a + 0.5) & (t < b - 0.5)
    err = np.angle(np.exp(1j * (ex.theta_at(t[sel] - shift) - theta[sel])))
    return err, ex


@pytest.mark.parametrize("fmt", ["mcap", "csv"])
def test_tracked_phase_against_the_true_angle(tmp_path, sim, fmt):
    rec, truth = sim
    got, shift = _read(tmp_path, rec, fmt)
    err, ex = _phase_error(got, truth, shift)
    err_up, _ = _phase_error(got, truth, shift, "run_up_s")
    med = np.degrees(np.median(np.abs(err)))
    omega = 264.0
    per_pulse = omega * (JITTER_S if fmt == "mcap" else 1e-3 / np.sqrt(12))
    print(f"\n{fmt}: steady median |phase error| {med:.3f} deg, RMS "
          f"{np.degrees(np.sqrt(np.mean(err**2))):.3f} deg; run-up RMS "
          f"{np.degrees(np.sqrt(np.mean(err_up**2))):.3f} deg; phase_std_rad "
          f"{np.degrees(ex.phase_std_rad):.3f} deg (one pulse's timing: "
          f"{np.degrees(per_pulse):.3f} deg)")
    assert ex.phase_absolute
    # the goal: 1 % of k1 at 2e7 is ~0.55 deg of phase
    assert med < (0.15 if fmt == "mcap" else 0.5)
    assert ex.phase_std_rad == pytest.approx(per_pulse, rel=0.3)


def test_the_declared_delay_is_honoured(tmp_path, sim):
    rec, truth = sim
    got, shift = _read(tmp_path, rec, "mcap")
    err, _ = _phase_error(got, truth, shift)
    ignored, _ = _phase_error(got, truth, shift, machine=_machine(phase_pulse_delay_s=0.0))
    lag_deg = np.degrees(264.0 * DELAY_S)
    print(f"\ndelay {1e3 * DELAY_S:.1f} ms ({lag_deg:.2f} deg at 264 rad/s): mean error "
          f"{np.degrees(np.mean(err)):.3f} deg honoured, "
          f"{np.degrees(np.mean(ignored)):.3f} deg ignored")
    assert abs(np.degrees(np.mean(err))) < 0.05
    # ignored, each pulse is taken for the reference angle too late: the tracked
    # angle falls behind the true one by omega * delay
    assert np.degrees(np.mean(ignored)) == pytest.approx(-lag_deg, rel=0.05)


def test_the_reference_angle_is_honoured(tmp_path, sim):
    rec, truth = sim
    got, shift = _read(tmp_path, rec, "mcap")
    err, _ = _phase_error(got, truth, shift)
    at_zero, _ = _phase_error(got, truth, shift, machine=_machine(phase_ref_rad=0.0))
    print(f"\nphase_ref_rad pi/2: mean error {np.degrees(np.mean(err)):.3f} deg; read as 0: "
          f"{np.degrees(np.mean(at_zero)):.2f} deg")
    assert abs(np.degrees(np.mean(err))) < 0.05
    assert np.degrees(np.mean(at_zero)) == pytest.approx(-90.0, abs=0.1)


def test_missed_pulses_cost_no_phase(tmp_path, sim):
    rec, truth = sim
    rng = np.random.default_rng(3)
    keep = rng.uniform(size=rec.phase_pulse_t_s.size) > 0.05  # 5 % of the pulses lost
    got, shift = _read(tmp_path, dataclasses.replace(
        rec, phase_pulse_t_s=rec.phase_pulse_t_s[keep]), "mcap")
    assert any("gap" in w.message for w in got.warnings)
    err, ex = _phase_error(got, truth, shift)
    print(f"\n{int((~keep).sum())} pulses missed: steady median |phase error| "
          f"{np.degrees(np.median(np.abs(err))):.3f} deg, worst "
          f"{np.degrees(np.max(np.abs(err))):.3f} deg")
    assert np.max(np.abs(err)) < np.radians(1.0)  # no revolution miscounted


def test_csv_worst_case_whole_samples_per_revolution(tmp_path):
    # 40 Hz at 1 kHz without speed wander: every pulse falls at the same point
    # of its sample, so the rounding does not average out over the pulses
    rec, truth = _simulate(omega_op=2 * np.pi * 40.0, wander=0.0, seed=22)
    got, shift = _read(tmp_path, rec, "csv")
    err, ex = _phase_error(got, truth, shift)
    med = np.degrees(np.median(np.abs(err)))
    print(f"\ncsv, 25 samples per revolution: steady median |phase error| {med:.2f} deg, "
          f"phase_std_rad {np.degrees(ex.phase_std_rad):.2f} deg (half a sample: "
          f"{0.5 * 360 * 40 / 1000:.1f} deg)")
    assert np.median(np.abs(err)) <= 2.0 * ex.phase_std_rad
    assert med <= 0.5 * 360 * 40 / 1000


def test_without_pulses_the_phase_is_relative(tmp_path, sim):
    rec, truth = sim
    got, shift = _read(tmp_path, dataclasses.replace(rec, phase_pulse_t_s=None), "mcap")
    (ex,) = track_excitation(got, segment.split_passes(got))
    assert not ex.phase_absolute and np.isnan(ex.phase_std_rad)


def test_omega_with_and_without_the_pulse(tmp_path, sim):
    rec, truth = sim
    tp = truth["phase_pulse"]
    t, w = np.asarray(tp["theta_t_s"]), np.asarray(tp["omega_rad_s"])
    rms = {}
    for label, r in (("pulse", rec), ("pickup", dataclasses.replace(rec, phase_pulse_t_s=None))):
        got, shift = _read(tmp_path, r, "mcap")
        (ex,) = track_excitation(got, segment.split_passes(got))
        for part in ("run_up_s", "steady_s"):
            a, b = truth["passes"][0][part]
            sel = (t > a + 0.3) & (t < b - 0.3) & (w > 60.0)  # vibrating, 0.3 s clear
            rms[label, part] = np.sqrt(np.mean((ex.omega_at(t[sel] - shift) - w[sel]) ** 2))
    print("\nomega RMS, rad/s: " + ", ".join(f"{lb} {pt[:-2]} {v:.4f}"
                                             for (lb, pt), v in rms.items()))
    # the pulses' spacing reads the speed on a sweep better than the late pickup does
    assert rms["pulse", "run_up_s"] < rms["pickup", "run_up_s"]
    assert rms["pulse", "steady_s"] < 0.1  # 0.04 % of omega_op
