"""Steady-state response: Cramer cross-check, limits, vectorization."""

import numpy as np
import pytest

from pipeline.model import (
    Machine,
    cramer_amplitudes,
    damping_matrix,
    drum_dynamic_stiffness,
    mass_matrix,
    natural_modes,
    steady_response,
    stiffness_matrix,
)

K1_CASES = [1e7, 2e7, 4e7, 6e7]


def damped(c2=1e4, c3=1e4) -> Machine:
    return Machine(**{**Machine.paper().__dict__, "c2_ns_per_m": c2, "c3_ns_per_m": c3})


def grid_off_resonance(m, k1):
    w = np.linspace(0.5, 400.0, 4001)
    wn = natural_modes(m, k1).omega_n_rad_s
    keep = np.all(np.abs(w[:, None] - wn[None]) > 0.05, axis=1)
    return w[keep]


@pytest.mark.parametrize("k1", K1_CASES)
def test_undamped_response_matches_cramer_expressions(k1):
    """Eq. (28)-(30) with the corrected coefficients, to 1e-9."""
    m = Machine.paper()
    w = grid_off_resonance(m, k1)
    r = steady_response(m, k1, w)
    a1, ax, aphi = cramer_amplitudes(m, k1, w)
    for got, ref in ((r.x1_m, a1), (r.x_m, ax), (r.phi_rad, aphi)):
        assert np.all(got.imag == 0)
        np.testing.assert_allclose(got.real, ref, rtol=1e-9, atol=0)


def test_sensor_points_and_accelerations():
    m = Machine.paper()
    w = np.array([50.0, 150.0, 300.0])
    r = steady_response(m, 2e7, w)
    np.testing.assert_allclose(r.u_front_m, r.x_m - m.a_m * r.phi_rad, rtol=1e-14)
    np.testing.assert_allclose(r.u_rear_m, r.x_m + m.b_m * r.phi_rad, rtol=1e-14)
    np.testing.assert_allclose(r.accel("drum"), -(w**2) * r.x1_m, rtol=1e-14)
    np.testing.assert_allclose(r.accel("rear"), -(w**2) * r.u_rear_m, rtol=1e-14)
    np.testing.assert_allclose(r.q[:, 1], r.x_m)


@pytest.mark.parametrize("k1", [1e7, 6e7])
def test_damped_response_tends_to_undamped(k1):
    """The gap shrinks linearly with the damping scale (first-order perturbation)."""
    w = np.linspace(1.0, 400.0, 400)
    wn = natural_modes(Machine.paper(), k1).omega_n_rad_s
    # the damping only matters near a resonance; stay 5 % away from each
    w = w[np.all(np.abs(w[:, None] / wn[None] - 1.0) > 0.05, axis=1)]
    ref = steady_response(Machine.paper(), k1, w).q
    gaps = []
    for s in (1e-2, 1e-3, 1e-4, 1e-5):
        q = steady_response(damped(1e4 * s, 1e4 * s), k1, w, c1_ns_per_m=1e5 * s).q
        gaps.append(np.max(np.abs(q - ref) / np.abs(ref).max(axis=0)))
    gaps = np.array(gaps)
    assert gaps[-1] < 1e-4
    ratios = gaps[:-1] / gaps[1:]
    np.testing.assert_allclose(ratios, 10.0, rtol=0.2)


@pytest.mark.parametrize("k1", K1_CASES)
def test_static_limit(k1):
    """omega -> 0: X = K^-1 e1 m0r omega^2, a quasi-static deflection under a
    vanishing force."""
    m = damped()
    kinv_e1 = np.linalg.solve(stiffness_matrix(m, k1), np.array([1.0, 0.0, 0.0]))
    for w in (1e-3, 1e-2, 1e-1):
        q = steady_response(m, k1, np.array([w]), c1_ns_per_m=2e5).q[0]
        static = kinv_e1 * m.m0r_kgm * w**2
        # relative correction is O(omega C / K + omega^2 M / K)
        np.testing.assert_allclose(q, static, rtol=1e-2 * w / 1e-1 + 1e-12)
    assert np.all(steady_response(m, k1, np.array([0.0])).q == 0)


def test_high_frequency_asymptote_is_m0r_over_m1():
    m = Machine.paper()
    r = steady_response(m, 6e7, np.array([1e5, 1e6]))
    np.testing.assert_allclose(np.abs(r.x1_m), m.m0r_kgm / m.m1_kg, rtol=1e-3)
    assert np.all(r.x1_m.real < 0)  # drum in antiphase with the force


def test_isolation_definition():
    m = Machine.paper()
    r = steady_response(m, 2e7, np.array([205.0]))
    assert r.isolation_pct[0] == pytest.approx(100 * (1 - abs(r.x_m[0]) / abs(r.x1_m[0])))


def test_m0r_override_scales_linearly():
    m = Machine.paper()
    w = np.array([80.0, 250.0])
    np.testing.assert_allclose(
        steady_response(m, 2e7, w, m0r_kgm=5.0).q, 2.5 * steady_response(m, 2e7, w).q, rtol=1e-14
    )


def test_hundred_thousand_frequencies_in_one_call():
    m = damped()
    w = np.linspace(0.0, 400.0, 100_000)
    r = steady_response(m, 2e7, w, c1_ns_per_m=1e5)
    assert r.x1_m.shape == (100_000,)
    assert np.all(np.isfinite(r.q))
    # spot-check one frequency against a scalar solve
    i = 51_234
    Z = (stiffness_matrix(m, 2e7) - w[i] ** 2 * mass_matrix(m)
         + 1j * w[i] * damping_matrix(m, 1e5))
    x = np.linalg.solve(Z, np.array([m.m0r_kgm * w[i] ** 2, 0, 0]))
    np.testing.assert_allclose(r.q[i], x, rtol=1e-12)


def test_chassis_to_drum_ratio_does_not_depend_on_k1():
    """Rows 2-3 of eq. (25) hold no k1: the chassis sees the drum only
    through the mount, so Ax/A1 and Aphi/A1 (hence the isolation degree) are
    the same for every soil."""
    m = Machine.paper()
    w = np.array([30.0, 200.0, 350.0])
    soft, stiff = steady_response(m, 1e7, w), steady_response(m, 6e7, w)
    np.testing.assert_allclose(soft.x_m / soft.x1_m, stiff.x_m / stiff.x1_m, rtol=1e-10)
    np.testing.assert_allclose(soft.phi_rad / soft.x1_m, stiff.phi_rad / stiff.x1_m, rtol=1e-10)
    np.testing.assert_allclose(soft.isolation_pct, stiff.isolation_pct, rtol=1e-10)


def test_drum_dynamic_stiffness_is_the_whole_models_receptance_without_the_soil():
    # D(omega) written out (2x2 chassis inverse) against the full 3x3 steady
    # solve, over a range that crosses the chassis modes and the drum mode
    machine = damped(c2=1e4, c3=2e4)
    omega = np.geomspace(2.0, 2000.0, 3000)
    k1, c1 = 3e7, 6e4
    x1 = steady_response(machine, k1, omega, c1).x1_m
    expected = machine.m0r_kgm * omega**2 / x1 - k1 - 1j * omega * c1
    got = drum_dynamic_stiffness(machine, omega)
    assert np.max(np.abs(got - expected) / np.abs(expected + k1)) < 1e-9
