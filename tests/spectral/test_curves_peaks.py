"""Measured response curves and resonance candidates."""

from __future__ import annotations

import numpy as np

from pipeline.model import natural_modes
from pipeline.results.spectral import ResponseCurve
from pipeline.spectral import find_peaks, response_curves


def curves_of(tr):
    return response_curves(tr.sim.window, tr.excitation, tr.chassis)


def test_curves_per_sweep_carry_speed_uncertainty(linear_tracked):
    tr = linear_tracked
    curves = curves_of(tr)
    assert [c.direction for c in curves] == ["run_up", "run_down"]
    ex = tr.excitation
    for c, sub in zip(curves, (tr.sim.window.run_up, tr.sim.window.run_down), strict=True):
        assert np.all((c.t_s >= sub[0]) & (c.t_s < sub[1]))
        idx = np.searchsorted(ex.t_s, c.t_s)
        assert np.array_equal(c.omega_std_rad_s, ex.omega_std_rad_s[idx])
        assert np.all(c.omega_std_rad_s > 0)
        assert c.a1_m.shape == c.ax_m.shape == c.aphi_rad.shape == c.omega_rad_s.shape
        # far above resonance the sweep is quasi-steady: the steady response holds
        hi = c.omega_rad_s > 220.0
        truth = tr.sim.steady_truth(c.omega_rad_s[hi])
        assert np.allclose(c.a1_m[hi], np.abs(truth.x1_m), rtol=0.03)
        assert np.allclose(c.ax_m[hi], np.abs(truth.x_m), rtol=0.05)


def test_resonance_candidates_on_the_sweeps(linear_tracked):
    tr = linear_tracked
    wn3 = natural_modes(tr.sim.machine, tr.sim.k1).omega_n_rad_s[2]
    found = {}
    for c in curves_of(tr):
        peaks = find_peaks(c)
        assert len(peaks) == 1, peaks
        p = peaks[0]
        found[c.direction] = p.omega_rad_s
        assert abs(p.omega_rad_s / wn3 - 1) < 0.2
        assert p.prominence > 6.0 and p.amplitude_m > 0
    # the fast sweep drags the peak along: later on the run-up than on the run-down
    assert found["run_up"] > found["run_down"]


def sdof_curve(zeta=0.05, wn=120.0, noise=0.01, seed=0):
    rng = np.random.default_rng(seed)
    w = np.linspace(40.0, 260.0, 2000)
    amp = 1e-3 / np.sqrt((1 - (w / wn) ** 2) ** 2 + (2 * zeta * w / wn) ** 2)
    amp *= 1 + noise * rng.standard_normal(w.size)
    t = np.arange(w.size) * 0.002
    return ResponseCurve("run_up", t, w, np.full(w.size, 0.1), amp, None, None)


def test_peak_frequency_and_half_power_width_of_a_light_resonance():
    zeta, wn = 0.05, 120.0
    (p,) = find_peaks(sdof_curve(zeta, wn))
    assert abs(p.omega_rad_s / (wn * np.sqrt(1 - 2 * zeta**2)) - 1) < 0.01
    assert abs(p.amplitude_m / (1e-3 / (2 * zeta * np.sqrt(1 - zeta**2))) - 1) < 0.03
    assert abs(p.half_power_width_rad_s / (2 * zeta * wn) - 1) < 0.1


def test_no_candidates_on_a_curve_without_resonance():
    c = sdof_curve()
    flat = ResponseCurve("run_down", c.t_s, c.omega_rad_s, c.omega_std_rad_s,
                         1e-3 * (1 + 0.01 * np.random.default_rng(1).standard_normal(c.t_s.size)),
                         None, None)
    assert find_peaks(flat) == []
    assert find_peaks(flat, quantity="ax") == []


def test_sample_resonances_are_found_near_omega_n3():
    """On the samples that cross resonance, one candidate per sweep: on the
    run-down within 5 % of the model's omega_n3, on the run-up dragged up by
    the sweep (within 25 %); none on the pass that never crosses."""
    from pipeline.tracking import chassis_motion, order_amplitudes, track_excitation
    from tests.tracking.sample_truth import available, load

    names = [n for n in ("paper_compaction_run.mcap", "heavy_roller.mcap", "low_speed.mcap")
             if available(n)]
    if not names:
        import pytest

        pytest.skip("samples not generated")
    for name in names:
        log = load(name)
        exs = track_excitation(log.recording, log.windows)
        for w, ex, p in zip(log.windows, exs, log.truth["passes"], strict=True):
            o = order_amplitudes(log.recording, w, ex)
            curves = response_curves(w, ex, chassis_motion(o, ex, log.recording.machine))
            for c in curves:
                peaks = find_peaks(c)
                print(f"\n{name} pass {p['index']} {c.direction}: omega_n3 "
                      f"{p['omega_n3_rad_s']:.1f}, candidates "
                      f"{[round(q.omega_rad_s, 1) for q in peaks]}")
                if not p["crossed_omega_n3"]:
                    assert peaks == []
                    continue
                assert len(peaks) == 1
                r = peaks[0].omega_rad_s / p["omega_n3_rad_s"]
                assert (0.95 < r < 1.05) if c.direction == "run_down" else (1.0 < r < 1.25)
