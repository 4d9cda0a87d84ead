"""The stiffness track's inversion against the model's steady-state response
(analytic truth) and its sensitivities against finite differences of the
model's amplitude."""

import numpy as np
import pytest

from pipeline.fit.track import WEAK_HALF_WIDTH, TrackBasis, TrackPoints, stiffness_track
from pipeline.model import steady_response
from pipeline.model.tolerances import calibrated
from pipeline.simulate.samples import paper_damped

W = 264.0


def _points(machine, k1, c1, n=5, pulse=False, scale=1.0):
    w = np.full(n, W)
    x1 = scale * steady_response(machine, k1, w, c1).x1_m
    if not pulse:
        x1 = x1 * np.exp(1j * 0.7)  # amplitude evidence ignores the phase
    return TrackPoints(t_s=np.arange(n) * 0.1, x1_m=x1, omega_rad_s=w,
                       omega_std_rad_s=np.zeros(n), usable=np.ones(n, bool),
                       lifted=np.zeros(n, bool), noise_m=np.zeros(n), resolution_s=0.28,
                       phase_absolute=pulse, phase_std_rad=0.0)


def _basis(c1, scale=1.0, cov=None, k1_ref=2e7):
    return TrackBasis(c1, scale, np.zeros((2, 2)) if cov is None else cov, k1_ref, "sweep")


@pytest.mark.parametrize("k1", [1e7, 2e7, 4e7, 8e7])
@pytest.mark.parametrize("pulse", [False, True])
def test_inversion_recovers_the_models_soil(k1, pulse):
    m = calibrated(paper_damped())
    c1 = 2 * 0.2 * np.sqrt(k1 * m.m1_kg)
    tr = stiffness_track(m, _points(m, k1, c1, pulse=pulse, scale=1.03),
                         _basis(c1, scale=1.03, k1_ref=k1))
    assert np.allclose(tr.k1_n_per_m, k1, rtol=1e-9)
    assert np.allclose(tr.c1_ns_per_m, c1, rtol=1e-6)
    assert tr.evidence == ("pulse" if pulse else "amplitude")


@pytest.mark.parametrize("k1", [1e7, 2e7, 4e7])
def test_scale_uncertainty_follows_the_models_amplitude_sensitivity(k1):
    """1-sigma of log k1 from a 1 % scale equals 1 % over d ln|X1| / d ln k1,
    the latter by finite differences of the model (no closed form shared)."""
    m = calibrated(paper_damped())
    c1 = 2 * 0.2 * np.sqrt(k1 * m.m1_kg)
    amp = lambda k: abs(steady_response(m, k, np.array([W]), c1).x1_m[0])  # noqa: E731
    h = 1e-4
    s_model = (np.log(amp(k1 * (1 + h))) - np.log(amp(k1))) / h
    cov = np.diag([0.0, 0.01**2])
    tr = stiffness_track(m, _points(m, k1, c1), _basis(c1, cov=cov, k1_ref=k1))
    sd = tr.k1_rel_std_shared  # the scale's part; the model floor is per point
    print(f"k1 {k1:.0e}: d ln A / d ln k1 = {s_model:.3f}, track sd {100 * sd[0]:.2f} %")
    assert np.allclose(sd, 0.01 / abs(s_model), rtol=1e-3)
    half = np.expm1(1.959963984540054 * np.hypot(tr.k1_rel_std_pass, sd))
    assert np.array_equal(tr.flag == "weak", half > WEAK_HALF_WIDTH)


def test_weak_marks_only_intervals_too_wide_to_use():
    """An ordinary interval (a 1 % scale) is good on soft and on stiff soil; a
    10 % scale uncertainty on soft soil (k1 moves ~13 x the amplitude) is weak."""
    m = calibrated(paper_damped())
    for k1, scale_sd, want in ((1e7, 0.002, "good"), (4e7, 0.01, "good"), (1e7, 0.1, "weak")):
        c1 = 2 * 0.2 * np.sqrt(k1 * m.m1_kg)
        tr = stiffness_track(m, _points(m, k1, c1),
                             _basis(c1, cov=np.diag([0.0, scale_sd**2]), k1_ref=k1))
        assert set(tr.flag) == {want}, (k1, scale_sd)


def test_machine_tolerance_widens_and_lifted_points_are_empty():
    m0 = calibrated(paper_damped())
    m1 = calibrated(paper_damped(), m1_kg=0.02)
    c1 = 2 * 0.2 * np.sqrt(2e7 * 2000.0)
    pts = _points(m0, 2e7, c1)
    narrow = stiffness_track(m0, pts, _basis(c1))
    wide = stiffness_track(m1, pts, _basis(c1))
    # m1 enters D = -m1 omega^2 + ...: 2 % of m1 is about 2 % of m1 omega^2 in k1
    assert np.all(narrow.k1_rel_std_shared < 1e-9)
    assert np.all(wide.k1_rel_std_shared > 0.05)
    assert np.allclose(wide.k1_rel_std_pass, narrow.k1_rel_std_pass)
    lifted = np.zeros(5, bool)
    lifted[2] = True
    import dataclasses
    tr = stiffness_track(m1, dataclasses.replace(pts, lifted=lifted), _basis(c1))
    assert tr.flag[2] == "lifted" and np.isnan(tr.k1_n_per_m[2])
    assert np.isfinite(tr.k1_n_per_m[[0, 1, 3, 4]]).all()
