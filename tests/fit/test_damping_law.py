"""The damping law's estimator on steady responses written from the soil's
law and a pulse delay, and the one-sided bracket."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.fit.damping_law import LawFit, c1_at, one_sided, pass_law
from pipeline.fit.law_pass import law_name
from pipeline.fit.track import TrackBasis, TrackPoints, stiffness_track
from pipeline.model import drum_dynamic_stiffness, omega_n3
from pipeline.model.tolerances import calibrated
from pipeline.simulate.samples import paper_damped

MACHINE = dataclasses.replace(paper_damped(), m0r_kgm=1.0)
K1 = 2e7


def _frames(n_law: float, delay_s: float, c1_ref: float) -> TrackPoints:
    """Steady responses at sweep-like frequencies on both sides of the
    resonance and at the operating speed, each led by ``omega delay``; far
    apart in time (no chirp)."""
    wn = omega_n3(MACHINE, K1)
    w = np.concatenate([np.linspace(0.35, 0.65, 12) * wn, np.linspace(1.5, 2.5, 12) * wn,
                        np.full(40, 2.5 * wn)])
    c1 = c1_ref * (w / wn) ** -n_law
    x1 = MACHINE.m0r_kgm * w**2 / (K1 + 1j * w * c1 + drum_dynamic_stiffness(MACHINE, w))
    x1 = x1 * np.exp(1j * w * delay_s)
    n = w.size
    return TrackPoints(t_s=np.arange(n) * 1e3, x1_m=x1, omega_rad_s=w,
                       omega_std_rad_s=np.zeros(n), usable=np.ones(n, bool),
                       lifted=np.zeros(n, bool), noise_m=1e-4 * np.abs(x1),
                       resolution_s=0.28, phase_absolute=True, phase_std_rad=1e-3)


@pytest.mark.parametrize("n_law, delay_s", [(0.0, 0.0), (1.0, 0.0), (0.0, 4e-4), (1.0, 6e-4),
                                            (0.5, 2e-4)])
def test_law_and_delay_come_back_from_their_frames(n_law, delay_s):
    wn = omega_n3(MACHINE, K1)
    got = pass_law(MACHINE, [_frames(n_law, delay_s, 0.4 * K1 / wn)], K1, 1.0, (5e-4, 3e-4))
    assert abs(got.n - n_law) <= 0.05
    assert abs(got.delay_s - delay_s) <= 2e-5


def test_no_law_from_one_side_of_the_resonance():
    pts = _frames(1.0, 0.0, 8e4)
    above = pts.omega_rad_s > omega_n3(MACHINE, K1)
    one = dataclasses.replace(pts, usable=above)
    assert pass_law(MACHINE, [one], K1, 1.0, (5e-4, 3e-4)) is None


def test_selection_and_bracket():
    assert law_name(LawFit(0.84, 0.1, 0.0, 1e-5))[0] == "loss_factor"
    assert law_name(LawFit(-0.03, 0.1, 0.0, 1e-5))[0] == "viscous"
    assert law_name(LawFit(0.5, 0.1, 0.0, 1e-5)) == ("exponent", 0.5)
    # c1 = eta k1 / omega under n = 1, fixed under n = 0
    assert c1_at(1e5, 200.0, 100.0, 1.0) == pytest.approx(5e4)
    assert c1_at(1e5, 200.0, 100.0, 0.0) == pytest.approx(1e5)
    lo, hi = one_sided(1.0, 0.9, 1.1, 0.8)
    assert hi == pytest.approx(1.1) and lo < 0.8 < 1.0


def test_track_interval_reaches_the_loss_factors_k1():
    """Without the pulse, a track on a viscous reading covers the k1 the same
    amplitude gives under a loss factor (the soil's truth written from it)."""
    wn = omega_n3(MACHINE, K1)
    c_ref = 0.4 * K1 / wn  # eta 0.4: the sweep's viscous c1 at the resonance
    pts = dataclasses.replace(_frames(1.0, 0.0, c_ref), phase_absolute=False)
    op = pts.omega_rad_s > 1.4 * wn
    pts = dataclasses.replace(pts, usable=op)
    basis = TrackBasis(c_ref, 1.0, np.zeros((2, 2)), K1, "sweep")
    tr = stiffness_track(calibrated(MACHINE), pts, basis)
    k = tr.k1_n_per_m[op]
    assert np.all(k > 1.02 * K1)  # the viscous reading is high
    assert np.all((tr.k1_low_n_per_m[op] <= K1) & (K1 <= tr.k1_high_n_per_m[op]))
    measured = stiffness_track(calibrated(MACHINE), pts, dataclasses.replace(
        basis, law_measured=True))
    assert np.all(measured.k1_low_n_per_m[op] > K1)  # the bracket is what covers it
