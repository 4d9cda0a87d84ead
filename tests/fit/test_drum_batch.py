"""The batched drum recursion (:mod:`pipeline.model.drum_batch`) against the
one-trial path and against the model's analytic steady state."""

import numpy as np

from pipeline.model import Machine, steady_response
from pipeline.model.drum_batch import drum_accel_many, drum_poles_many
from pipeline.model.drum_filter import DriveForce, drum_accel_from_steady, drum_poles, held_force

K1 = np.array([1e7, 2e7, 5e7, 1.5e8])  # N/m
C1 = np.array([1e4, 3e4, 8e4, 2e5])  # N s/m
DT = 1e-3  # s


def _force(machine, theta, omega, domega):
    f = machine.m0r_kgm * (omega**2 * np.sin(theta) - domega * np.cos(theta))
    return DriveForce(f, 1, held_force(f))


def test_batch_equals_one_at_a_time_on_a_sweep():
    m = Machine.paper()
    w = np.linspace(60.0, 260.0, 4000)
    th = 0.3 + np.cumsum(w) * DT
    dw = np.gradient(w, DT)
    drive = _force(m, th, w, dw)
    ps = drum_poles_many([m] * K1.size, K1, C1)
    assert ps.ok.all()
    many = drum_accel_many(ps, [drive] * K1.size, DT, np.full(K1.size, th[0]),
                           np.full(K1.size, w[0]), np.full(K1.size, m.m0r_kgm))
    for i, (k1, c1) in enumerate(zip(K1, C1, strict=True)):
        one = drum_accel_from_steady(drum_poles(m, k1, c1), drive, DT, th[0], w[0],
                                     m.m0r_kgm)
        assert np.max(np.abs(many[i] - one)) <= 1e-10 * np.max(np.abs(one))


def test_batch_holds_the_analytic_steady_state():
    m = Machine.paper()
    omega = 180.0  # rad/s, constant: started from the steady state it stays there
    dt = DT / 4  # s: omega h = 0.045, where the hold errs by about 2e-7
    t = np.arange(8000) * dt
    th = omega * t + 0.7
    drive = _force(m, th, np.full(t.size, omega), np.zeros(t.size))
    ps = drum_poles_many([m] * K1.size, K1, C1)
    many = drum_accel_many(ps, [drive] * K1.size, dt, np.full(K1.size, th[0]),
                           np.full(K1.size, omega), np.full(K1.size, m.m0r_kgm))
    for i, (k1, c1) in enumerate(zip(K1, C1, strict=True)):
        x = steady_response(m, k1, np.array([omega]), c1).q[0, 0]  # drum amplitude (m)
        exact = (-omega**2 * x * np.exp(1j * th)).imag
        assert np.max(np.abs(many[i] - exact)) <= 1e-6 * np.max(np.abs(exact))
