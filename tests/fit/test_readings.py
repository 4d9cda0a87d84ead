"""The 1-DOF readings, the model's lift-off prediction and the operating point."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.fit.passfit import peak_omega_rad_s
from pipeline.fit.readings import (
    dynamic_soil_force_n,
    k1_kb_n_per_m,
    k1_sdof_n_per_m,
    liftoff_warning,
    operating_point,
)
from pipeline.model import Machine, steady_response
from pipeline.results.spectral import ResponseCurve
from pipeline.results.tracking import ChassisMotion, Excitation
from pipeline.spectral import find_peaks

from .simpass import paper_damped_machine


def test_sdof_reading_is_drum_mass_times_peak_frequency_squared():
    assert k1_sdof_n_per_m(Machine.paper(), 100.0) == pytest.approx(2000.0 * 1e4)


def test_contact_stiffness_equals_k1_plus_the_mount_force_share():
    """Drum equation: F - m1 a1 = (k1 + i w c1) X1 + (k2 + i w c2)(X1 - X + a Phi)."""
    m = paper_damped_machine()
    k1, c1, w = 3e7, 4e4, 250.0
    r = steady_response(m, k1, np.array([w]), c1)
    X1, X, P = r.x1_m[0], r.x_m[0], r.phi_rad[0]
    mount = (m.k2_n_per_m + 1j * w * m.c2_ns_per_m) * (X1 - X + m.a_m * P) / X1
    expected = k1 + mount.real
    got = k1_kb_n_per_m(m, w, abs(X1), k1, c1)
    assert got == pytest.approx(expected, rel=1e-9)
    assert got != pytest.approx(k1, rel=1e-3)


def test_contact_stiffness_is_k1_when_the_mounts_are_negligible():
    p = paper_damped_machine()
    soft = Machine(**{**p.__dict__, "k2_n_per_m": 1.0, "c2_ns_per_m": 0.0})
    k1, c1, w = 3e7, 4e4, 250.0
    a1 = abs(steady_response(soft, k1, np.array([w]), c1).x1_m[0])
    assert k1_kb_n_per_m(soft, w, a1, k1, c1) == pytest.approx(k1, rel=1e-6)


def test_liftoff_warning_when_dynamic_soil_force_exceeds_static_load():
    m = paper_damped_machine()
    w = 264.0
    assert dynamic_soil_force_n(m, 6e7, 5e4, w) > m.static_drum_load_n
    assert "static drum load" in liftoff_warning(m, 6e7, 5e4, w)
    assert dynamic_soil_force_n(m, 1e7, 2e4, w) < m.static_drum_load_n
    assert liftoff_warning(m, 1e7, 2e4, w) is None
    # below resonance the drum barely moves
    assert liftoff_warning(m, 6e7, 5e4, 50.0) is None


def test_operating_point_takes_steady_medians():
    t = np.linspace(0, 10, 1001)
    w = np.where(t < 5, 100.0, 200.0)
    ex = Excitation(t, w, w * 0, w * 0, np.cumsum(w) * 0.01, np.ones(t.size, bool), 0.0, 0.0)
    x1 = np.where(t < 5, 3e-3, 1.2e-3) * np.exp(0.3j)
    ch = ChassisMotion(t, x1, x1 * 0.02, x1 * 1e-3)
    op = operating_point(ex, ch, (6.0, 9.0))
    assert op.omega_op_rad_s == 200.0
    assert op.a1_op_m == pytest.approx(1.2e-3)
    assert op.isolation_pct == pytest.approx(98.0)
    op_none = operating_point(ex, None, (6.0, 9.0))
    assert np.isnan(op_none.a1_op_m) and np.isnan(op_none.isolation_pct)


def test_peak_omega_averages_run_up_and_run_down_and_skips_chassis_modes():
    w = np.linspace(5, 300, 600)
    def curve(d, wp):
        a = 1.0 / np.sqrt((1 - (w / wp) ** 2) ** 2 + (0.2 * w / wp) ** 2)
        a = a + 50.0 * (np.abs(w - 20) < 2)  # a chassis-mode bump below 40 rad/s
        return ResponseCurve(d, w, w, w * 0, a, None, None)
    got = peak_omega_rad_s([curve("run_up", 110.0), curve("run_down", 100.0)])
    # the displacement peak of zeta = 0.1 lies at sqrt(1 - 2 zeta^2) of each omega_n
    assert got == pytest.approx(105.0 * np.sqrt(1 - 2 * 0.1**2), abs=0.6)
    assert np.isnan(peak_omega_rad_s([]))
    # from the peaks stage's peaks (the chain's way): the same, without finding them again
    curves = [curve("run_up", 110.0), curve("run_down", 100.0)]
    peaks = [pk for c in curves for pk in find_peaks(c)]
    assert peak_omega_rad_s(curves, peaks) == got
    assert np.isnan(peak_omega_rad_s(curves, []))
