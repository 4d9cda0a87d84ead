"""The drum-only time response against the analytic steady state and the
full-state response."""

import numpy as np

from pipeline.model import Machine, linear_response, modal_state_space, steady_response
from pipeline.model.time_response import drum_accel_response


def _machine() -> Machine:
    m = Machine.paper()
    return Machine(**{**m.__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})


def _steady(machine, k1, c1, omega, t):
    X = steady_response(machine, k1, np.array([omega]), c1).q[0]
    z0 = np.concatenate([X.imag, (1j * omega * X).imag])
    return (-(omega**2) * X[0] * np.exp(1j * omega * t)).imag, z0


def test_steady_state_sine_matches_analytic_amplitude():
    machine = _machine()
    dt = 1e-3
    t = np.arange(5000) * dt
    for k1, c1, omega in [(2e7, 3e4, 150.0), (4e7, 4e5, 264.0)]:
        expected, z0 = _steady(machine, k1, c1, omega, t)
        force = machine.m0r_kgm * omega**2 * np.sin(omega * t)
        got = drum_accel_response(modal_state_space(machine, k1, c1), force, dt, z0=z0)
        # the hold errs by ~(omega dt)^4 / 100 in amplitude, a little more at
        # the first samples where the force's second difference is copied
        assert np.max(np.abs(got - expected)) < 3e-4 * np.max(np.abs(expected))


def test_overdamped_drum_mode_and_decimation_match_full_response():
    # real eigenvalues: no conjugate pair to halve
    machine = _machine()
    dt = 1e-3
    t = np.arange(3000) * dt
    ss = modal_state_space(machine, 1e7, 8e6)
    assert np.sum(np.abs(ss.eigenvalues.imag) < 1e-9) >= 2
    _, z0 = _steady(machine, 1e7, 8e6, 90.0, t)
    force = machine.m0r_kgm * (90.0 + 10 * t) ** 2 * np.sin(90.0 * t + 5 * t**2)
    full = linear_response(ss, force, dt, z0=z0).point_accel_mps2[:, 0]
    for every in (1, 4):
        got = drum_accel_response(ss, force, dt, z0=z0, every=every)
        assert np.max(np.abs(got - full[::every])) < 1e-10 * np.max(np.abs(full))


def test_three_modes_as_one_recursion_match_the_full_response():
    # the usual case: three conjugate pairs, run as one third-order recursion
    machine = _machine()
    dt = 1e-3
    t = np.arange(6000) * dt
    for k1, c1 in [(5e6, 1e4), (3e7, 5e4), (1.5e8, 2e5)]:
        ss = modal_state_space(machine, k1, c1)
        assert ss.drum_output[0].size == 3
        _, z0 = _steady(machine, k1, c1, 80.0, t)
        theta = 80.0 * t + 15 * t**2
        force = machine.m0r_kgm * (80.0 + 30 * t) ** 2 * np.sin(theta)
        full = linear_response(ss, force, dt, z0=z0).point_accel_mps2[:, 0]
        for every in (1, 3):
            got = drum_accel_response(ss, force, dt, z0=z0, every=every)
            assert np.max(np.abs(got - full[::every])) < 1e-9 * np.max(np.abs(full))
        rest = drum_accel_response(ss, force, dt)  # from rest: no free part
        full0 = linear_response(ss, force, dt).point_accel_mps2[:, 0]
        assert np.max(np.abs(rest - full0)) < 1e-9 * np.max(np.abs(full0))
