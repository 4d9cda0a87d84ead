"""The fit's drum path built from poles and residues, against the analytic
steady state (Cramer's 3x3 solve) and the full-state modal response."""

import numpy as np

from pipeline.fit.drum_model import drive_force, simulate_drum_accel
from pipeline.model import Machine, linear_response, modal_state_space, steady_response
from pipeline.model.drum_filter import drum_accel_from_steady, drum_poles


def _machine() -> Machine:
    m = Machine.paper()
    return Machine(**{**m.__dict__, "c2_ns_per_m": 1e4, "c3_ns_per_m": 1e4})


def _steady_state(machine, k1, c1, theta0, omega0):
    """``[q, qdot]`` of the analytic steady response to ``m0r omega^2 sin(theta)``."""
    X = steady_response(machine, k1, np.array([omega0]), c1).q[0] * np.exp(1j * theta0)
    return np.concatenate([X.imag, (1j * omega0 * X).imag])


def test_constant_speed_from_the_steady_state_has_no_transient():
    # started in the steady state, a constant-speed drive must give the analytic
    # steady sinusoid from the first sample: any error in the start (written
    # with the residues) would ring at the modes' own frequencies
    machine = _machine()
    dt = 1e-3
    t = np.arange(4000) * dt
    for k1, c1, omega, theta0 in [(2e7, 3e4, 150.0, 0.4), (4e7, 4e5, 264.0, 2.0),
                                  (8e6, 2e4, 60.0, -1.0)]:
        X1 = steady_response(machine, k1, np.array([omega]), c1).x1_m[0]
        expected = (-(omega**2) * X1 * np.exp(1j * (theta0 + omega * t))).imag
        theta = theta0 + omega * t
        got = simulate_drum_accel(machine, k1, c1, theta, np.full(t.size, omega),
                                  np.zeros(t.size), dt)
        # the hold errs by ~(omega dt)^4 / 100 in amplitude
        assert np.max(np.abs(got - expected)) < 3e-4 * np.max(np.abs(expected))


def test_sweep_matches_the_full_state_response():
    machine = _machine()
    for dt, n in [(1e-3, 6000), (5e-3, 1200)]:  # 200 Hz is oversampled inside
        t = np.arange(n) * dt
        omega = 80.0 + 30 * t
        theta = 0.7 + 80.0 * t + 15 * t**2
        domega = np.full(n, 30.0)
        drive = drive_force(machine, theta, omega, domega, dt)
        assert (drive.sub > 1) == (dt > 1e-3)
        for k1, c1 in [(5e6, 1e4), (3e7, 5e4), (1.5e8, 2e5)]:
            ss = modal_state_space(machine, k1, c1)
            z0 = _steady_state(machine, k1, c1, theta[0], omega[0])
            full = linear_response(ss, drive.force_n, dt / drive.sub, z0=z0)
            expected = full.point_accel_mps2[::drive.sub, 0]
            got = drum_accel_from_steady(drum_poles(machine, k1, c1), drive, dt,
                                         theta[0], omega[0], machine.m0r_kgm)
            assert got.shape == expected.shape
            assert np.max(np.abs(got - expected)) < 1e-9 * np.max(np.abs(expected))


def test_overdamped_mode_takes_the_general_path():
    machine = _machine()
    dt = 1e-3
    t = np.arange(3000) * dt
    assert drum_poles(machine, 1e7, 8e6) is None  # real eigenvalues
    omega, theta = 90.0 + 10 * t, 90.0 * t + 5 * t**2
    got = simulate_drum_accel(machine, 1e7, 8e6, theta, omega, np.full(t.size, 10.0), dt)
    ss = modal_state_space(machine, 1e7, 8e6)
    force = drive_force(machine, theta, omega, np.full(t.size, 10.0), dt).force_n
    full = linear_response(ss, force, dt, z0=_steady_state(machine, 1e7, 8e6, 0.0, 90.0))
    expected = full.point_accel_mps2[:, 0]
    assert np.max(np.abs(got - expected)) < 1e-9 * np.max(np.abs(expected))


def test_at_rest_start_and_perturbed_machine_files():
    # omega0 <= 1 rad/s starts at rest; a machine file with other values (as the
    # tolerance budget makes) gets its own fixed parts, not a cached one's
    dt = 1e-3
    t = np.arange(3000) * dt
    omega = 0.5 + 60 * t
    theta = 0.5 * t + 30 * t**2
    for scale in (1.0, 1.05):
        m = _machine()
        m = Machine(**{**m.__dict__, "k2_n_per_m": m.k2_n_per_m * scale})
        drive = drive_force(m, theta, omega, np.full(t.size, 60.0), dt)
        got = drum_accel_from_steady(drum_poles(m, 3e7, 5e4), drive, dt, theta[0], omega[0],
                                     m.m0r_kgm)
        full = linear_response(modal_state_space(m, 3e7, 5e4), drive.force_n, dt)
        expected = full.point_accel_mps2[:, 0]
        assert np.max(np.abs(got - expected)) < 1e-9 * np.max(np.abs(expected))
