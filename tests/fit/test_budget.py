"""The uncertainty budget: the propagated tolerances agree with refits of a
perturbed machine file, a miscalibrated sensor moves the scale and not k1,
and the goodness of fit and the ends see what they should."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from pipeline.fit.timefit import fit_k1
from pipeline.model.tolerances import calibrated

from .conftest import sample_arrays
from .simpass import simulate_pass


@pytest.fixture(scope="module")
def sp():
    return simulate_pass(2e7, 0.15, noise_mps2=0.2, seed=3)


def _fit(sp, machine, drum=None):
    th, w, dw = sample_arrays(sp)
    return fit_k1(machine, sp.t_s, sp.drum if drum is None else drum,
                  np.ones(sp.t_s.size, bool), th, w, dw, sp.segments, 2.2e7)


@pytest.mark.parametrize("key", ["m1_kg", "k2_n_per_m", "m2_kg"])
def test_propagated_sensitivity_matches_a_refit(sp, key):
    base = _fit(sp, sp.machine)
    sigma = sp.machine.tolerance(key)
    linear = base.budget[f"machine:{key}"] / sigma  # |dlog k1 / dlog theta|
    moved = dataclasses.replace(sp.machine, **{key: getattr(sp.machine, key) * 1.02})
    refit = abs(np.log(_fit(sp, moved).k1_n_per_m / base.k1_n_per_m)) / np.log(1.02)
    print(f"\n{key}: |dlog k1/dlog theta| propagated {linear:.3f}, refit {refit:.3f}")
    assert linear == pytest.approx(refit, rel=0.15, abs=0.01)


def test_m1_passes_into_k1_nearly_one_to_one(sp):
    f = _fit(sp, sp.machine)
    ratio = f.budget["machine:m1_kg"] / sp.machine.tolerance("m1_kg")
    assert 0.95 < ratio < 1.2
    # no interval narrower than m1's tolerance allows
    assert np.log(f.k1_high_n_per_m / f.k1_n_per_m) >= 1.96 * sp.machine.tolerance("m1_kg")


def test_a_drum_reading_4_percent_high_moves_the_scale_not_k1(sp):
    exact = _fit(sp, sp.machine)
    high = _fit(sp, sp.machine, drum=sp.drum * 1.04)
    assert high.scale == pytest.approx(1.04 * exact.scale, rel=2e-3)
    assert high.k1_n_per_m == pytest.approx(exact.k1_n_per_m, rel=2e-3)
    assert high.k1_low_n_per_m < sp.k1_n_per_m < high.k1_high_n_per_m


def test_a_calibrated_machine_file_narrows_the_interval(sp):
    default = _fit(sp, sp.machine)
    weighed = _fit(sp, calibrated(sp.machine, m1_kg=0.005, k2_n_per_m=0.03, drum_gain=0.02,
                                  m0r_kgm=0.02))
    w_def = np.log(default.k1_high_n_per_m / default.k1_low_n_per_m)
    w_cal = np.log(weighed.k1_high_n_per_m / weighed.k1_low_n_per_m)
    print(f"\n95 % half-width: default tolerances {50 * w_def:.2f} %, "
          f"calibrated {50 * w_cal:.2f} %")
    assert w_cal < 0.4 * w_def
    assert weighed.k1_low_n_per_m < sp.k1_n_per_m < weighed.k1_high_n_per_m


def test_samples_in_g_stop_at_the_grid_with_their_scale(sp):
    f = _fit(sp, sp.machine, drum=sp.drum / 9.80665)
    assert not np.isfinite(f.k1_n_per_m)
    assert f.scale == pytest.approx(1 / 9.80665, rel=0.02)
