"""Time-domain response of the linear 3-DOF model to a sampled drum force.

State ``z = [q, dq/dt]``, ``dz/dt = A z + B F(t)``. The system is diagonalized
once (complex modes), and each modal coordinate is advanced by the exact
solution for a force that is linear between samples (first-order hold). Each
mode is then one first-order recursion, run by :func:`scipy.signal.lfilter`, so
an hour of 1 kHz log costs a fraction of a second.

A plain first-order hold reduces a sinusoid of frequency ``f`` sampled at ``fs``
by ``sinc(f/fs)^2`` (0.3 % at 30 Hz and 1 kHz). For a smooth force the default
pre-filter ``F - h^2 F''/12`` (the second difference over 12, as in Numerov's
method) cancels that to fourth order in ``omega h``: about ``(omega h)^4 / 100``,
1.5e-5 at 30 Hz and 1 kHz; pass ``smooth_force=False`` for steps and impulses.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import scipy.signal

from .drum_filter import foh_coefficients, free_state, held_force, third_order_filter
from .machine import Machine
from .matrices import damping_matrix, mass_matrix, sensor_matrix, stiffness_matrix


@dataclass(frozen=True)
class ModalStateSpace:
    """Diagonalized first-order form of the damped 3-DOF model."""

    eigenvalues: np.ndarray  # (6,) complex, 1/s
    vectors: np.ndarray  # (6, 6) complex, columns are modes of z
    input_gains: np.ndarray  # (6,) complex, V^-1 B
    m_inv: np.ndarray  # (3, 3)
    k: np.ndarray  # (3, 3)
    c: np.ndarray  # (3, 3)
    sensors: np.ndarray  # (3, 3): q -> [u_I1, u_I2, u_I3]

    # Derived once per decomposition (a fit simulates the same one many times).
    @cached_property
    def drum_output(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Modes to run, their weights in the drum acceleration, and the force's
        direct term: ``drum = f d - Re(w . eta[modes])``."""
        modes, weight = _conjugate_halves(self.eigenvalues)
        # qddot = M^-1 (e1 F - K q - C qdot); drum = sensors[0] . qddot
        row = self.sensors[0] @ self.m_inv
        w = (np.concatenate([row @ self.k, row @ self.c]) @ self.vectors)[modes] * weight
        return modes, w, float(row[0])

    def foh(self, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`.drum_filter.foh_coefficients` of the eigenvalues, kept per step."""
        cache = self.__dict__.setdefault("_foh_cache", {})
        key = float(dt_s)
        if key not in cache:
            cache[key] = foh_coefficients(self.eigenvalues, key)
        return cache[key]


def modal_state_space(
    machine: Machine, k1_n_per_m: float, c1_ns_per_m: float = 0.0
) -> ModalStateSpace:
    """Complex modal decomposition of ``A = [[0, I], [-M^-1 K, -M^-1 C]]``."""
    M = mass_matrix(machine)
    K = stiffness_matrix(machine, k1_n_per_m)
    C = damping_matrix(machine, c1_ns_per_m)
    m_inv = np.linalg.inv(M)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -m_inv @ K
    A[3:, 3:] = -m_inv @ C
    B = np.zeros(6)
    B[3:] = m_inv[:, 0]
    lam, V = np.linalg.eig(A)
    gains = np.linalg.solve(V, B.astype(complex))
    return ModalStateSpace(lam, V, gains, m_inv, K, C, sensor_matrix(machine))


@dataclass(frozen=True)
class TimeResponse:
    """Response sampled at the force's instants.

    ``q`` (n, 3) displacements ``[x1, x, phi]``; ``qdot`` velocities;
    ``qddot`` accelerations; ``point_accel_mps2`` (n, 3): drum, front, rear.
    """

    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    point_accel_mps2: np.ndarray


def linear_response(
    ss: ModalStateSpace,
    force_n: np.ndarray,
    dt_s: float,
    z0: np.ndarray | None = None,
    smooth_force: bool = True,
) -> TimeResponse:
    """Response to a drum force sampled uniformly at ``dt_s`` (first-order hold).

    Parameters
    ----------
    ss : ModalStateSpace
        From :func:`modal_state_space`.
    force_n : ndarray, shape (n,)
        Vertical force on the drum (N) at ``t = i dt``.
    dt_s : float
        Sample interval (s).
    z0 : ndarray, shape (6,), optional
        State at the first sample; default at rest.
    smooth_force : bool, optional
        Apply the fourth-order hold correction (default). Off for forces with
        jumps, where it would ring.

    Examples
    --------
    >>> import numpy as np
    >>> from pipeline.model import Machine
    >>> from pipeline.model.time_response import modal_state_space, linear_response
    >>> m = Machine.paper()
    >>> m = Machine(**{**m.__dict__, "c2_ns_per_m": 2e4, "c3_ns_per_m": 2e4})
    >>> ss = modal_state_space(m, 2e7, 2e4)
    >>> r = linear_response(ss, np.full(200000, 1e4), 1e-3, smooth_force=False)
    >>> round(float(r.q[-1, 0]) * 1e3, 4)   # settles to 10 kN / 20 MN/m (mm)
    0.5
    """
    f_raw = np.asarray(force_n, dtype=float)
    eta = _modal_coordinates(ss, f_raw, dt_s, z0, smooth_force)
    z = (ss.vectors @ eta).real.T
    q, qd = z[:, :3], z[:, 3:]
    qdd = (f_raw[:, None] * ss.m_inv[:, 0][None, :]) - (q @ ss.k.T + qd @ ss.c.T) @ ss.m_inv.T
    return TimeResponse(q, qd, qdd, qdd @ ss.sensors.T)


def _modal_coordinates(ss: ModalStateSpace, f_raw: np.ndarray, dt_s: float,
                       z0: np.ndarray | None, smooth_force: bool,
                       modes: np.ndarray | None = None) -> np.ndarray:
    """Modal coordinates ``eta`` (len(modes), n) at the force's instants
    (all six modes by default)."""
    f = held_force(f_raw, smooth_force)
    E, g0, g1 = ss.foh(dt_s)
    n = f.size
    modes = np.arange(6) if modes is None else modes
    eta = np.empty((modes.size, n), dtype=complex)
    eta0 = np.zeros(6, dtype=complex) if z0 is None else np.linalg.solve(ss.vectors, z0)
    for i, j in enumerate(modes):
        b = ss.input_gains[j] * np.array([g1[j], g0[j]])
        a = np.array([1.0, -E[j]])
        # sample 0 is the given state; recursion from sample 1 on
        zi = np.array([E[j] * eta0[j] + b[1] * f[0]])
        if n > 1:
            out, _ = scipy.signal.lfilter(b, a, f[1:], zi=zi)
            eta[i, 1:] = out
        eta[i, 0] = eta0[j]
    return eta


def _conjugate_halves(lam: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Modes to run and their weights in a real output: one of each complex
    conjugate pair counted twice (the other is its conjugate for a real force
    and state), real modes once. All six when the pairing is not clean."""
    scale = np.max(np.abs(lam)) if lam.size else 1.0
    upper = np.flatnonzero(lam.imag > 1e-9 * scale)
    lower = np.flatnonzero(lam.imag < -1e-9 * scale)
    real = np.flatnonzero(np.abs(lam.imag) <= 1e-9 * scale)
    paired = upper.size == lower.size
    if paired:
        # np.allclose(rtol=1e-9, atol=0) written out: this runs once per
        # decomposition, thousands of times in a fit, and allclose's checks
        # cost more than the comparison
        a, b = np.sort_complex(lam[upper]), np.sort_complex(np.conj(lam[lower]))
        paired = bool(np.all(np.abs(a - b) <= 1e-9 * np.abs(b)))
    if not paired:
        return np.arange(lam.size), np.ones(lam.size)
    modes = np.concatenate([upper, real])
    return modes, np.concatenate([np.full(upper.size, 2.0), np.ones(real.size)])


def drum_accel_response(
    ss: ModalStateSpace,
    force_n: np.ndarray,
    dt_s: float,
    z0: np.ndarray | None = None,
    smooth_force: bool = True,
    every: int = 1,
) -> np.ndarray:
    """Drum acceleration alone (m/s^2), as ``linear_response(...).point_accel_mps2[::every, 0]``.

    The drum sensor's acceleration is a fixed linear form of the state and the
    force, so it is formed straight from the modal coordinates (one complex
    dot product per sample) without the full ``q``, ``qdot``, ``qddot``.

    Parameters
    ----------
    ss, force_n, dt_s, z0, smooth_force
        As for :func:`linear_response`.
    every : int, optional
        Keep every ``every``-th sample (an oversampled force taken back to
        its log's rate).
    """
    f_raw = np.asarray(force_n, dtype=float)
    modes, w, direct = ss.drum_output
    if modes.size != 3 or f_raw.size < 2:
        eta = _modal_coordinates(ss, f_raw, dt_s, z0, smooth_force, modes)[:, ::every]
        return f_raw[::every] * direct - (w @ eta).real
    b, a, gain_g1, to_zi = _drum_filter(ss, dt_s)
    f = held_force(f_raw, smooth_force)
    eta0 = np.zeros(modes.size, complex) if z0 is None \
        else np.linalg.solve(ss.vectors, z0)[modes]
    # each mode's free part from sample 0 on is E^n (eta0 - gain g1 f[0]) (the
    # filter's own output at 0 is b0 f[0]); the state that carries it is linear in it
    zi = to_zi @ (w * (eta0 - gain_g1 * f[0]))
    y = scipy.signal.lfilter(b, a, f, zi=zi)[0]
    return f_raw[::every] * direct - y.real[::every]


def _drum_filter(ss: ModalStateSpace, dt_s: float):
    """The drum output's three modes as one filter, kept per step
    (:func:`.drum_filter.third_order_filter` of its poles and residues).

    Returns ``(b, a, gain g1, to_zi)``: ``to_zi @ c`` is the filter state whose
    free response is ``sum_m c_m E_m^n``.
    """
    cache = ss.__dict__.setdefault("_drum_filter_cache", {})
    key = float(dt_s)
    if key not in cache:
        modes, w, _ = ss.drum_output
        E, g0, g1 = (x[modes] for x in ss.foh(key))
        gain = ss.input_gains[modes]
        b, a, inv_e = third_order_filter(E, g0, g1, w * gain)
        # the state is linear in the free-response weights: its columns are
        # the states of unit weights
        to_zi = np.stack([free_state(a, inv_e, np.eye(3)[m]) for m in range(3)], axis=1)
        cache[key] = (np.array(b), np.array(a, complex), gain * g1, to_zi)
    return cache[key]
