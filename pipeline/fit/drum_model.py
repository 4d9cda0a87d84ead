"""The model side of the ``k1`` fit: the drum's simulated acceleration under
the tracked excitation, started from the steady state.

The force is that of a rotating unbalance whose speed changes; on a log
sampled coarsely against the excitation the force is interpolated onto a finer
internal grid, since the first-order hold's amplitude error grows as
``(omega h)^4``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from pipeline.model import Machine, modal_state_space, steady_response
from pipeline.model.drum_filter import (
    DriveForce,
    DrumPoles,
    drum_accel_from_steady,
    drum_poles,
    held_force,
)
from pipeline.model.time_response import drum_accel_response

#: Largest ``omega h`` of the model's internal time step: the first-order hold
#: with its smooth-force correction errs by about ``(omega h)^4 / 100`` in
#: amplitude, 8e-5 at 0.3 (264 rad/s at 1 kHz is 0.26, left as it is).
MAX_OMEGA_H = 0.3


def drum_force_n(machine: Machine, theta_rad: np.ndarray, omega_rad_s: np.ndarray,
                 domega_rad_s2: np.ndarray) -> np.ndarray:
    """``F = m0r (omega^2 sin theta - domega/dt cos theta)`` (N), the force of a
    rotating unbalance whose speed changes (second term: tangential inertia)."""
    return machine.m0r_kgm * (omega_rad_s**2 * np.sin(theta_rad)
                              - domega_rad_s2 * np.cos(theta_rad))


def steady_state0(machine: Machine, k1: float, c1: float, theta0: float,
                   omega0: float, ss=None) -> np.ndarray | None:
    """State ``[q, qdot]`` of the steady response at one instant, or None at rest.

    With the modal decomposition ``ss`` of the same model at hand it is summed
    over the modes, ``Z = V (V^-1 B) / (i omega - lambda) m0r omega^2`` (the
    same phasor as :func:`pipeline.model.steady_response`, without assembling
    and solving the 3x3 system again).
    """
    if omega0 <= 1.0:
        return None
    if ss is not None:
        Z = ss.vectors @ (ss.input_gains / (1j * omega0 - ss.eigenvalues))
        return (Z * (machine.m0r_kgm * omega0**2 * np.exp(1j * theta0))).imag
    X = steady_response(machine, k1, np.array([omega0]), c1).q[0]
    e = np.exp(1j * theta0)
    return np.concatenate([(X * e).imag, (1j * omega0 * X * e).imag])


def oversampling(omega_max_rad_s: float, dt_s: float) -> int:
    """Internal steps per sample that keep ``omega h`` at most ``MAX_OMEGA_H``."""
    if not (np.isfinite(omega_max_rad_s) and omega_max_rad_s > 0):
        return 1
    return max(1, int(np.ceil(omega_max_rad_s * dt_s / MAX_OMEGA_H - 1e-9)))


class DriveBasis(NamedTuple):
    """The tracked drive on the model's internal grid, split by its
    dependence on a time-base correction ``tau`` (s): there
    ``theta = theta0 + tau omega1 + tau^2 domega2 / 2`` and
    ``omega = omega1 + tau domega2`` (rad, rad/s), ``domega`` (rad/s^2) is
    unchanged; ``sub`` internal steps per log sample."""

    theta0: np.ndarray
    omega1: np.ndarray
    domega2: np.ndarray
    domega: np.ndarray
    sub: int


def drive_basis(theta_rad: np.ndarray, omega_rad_s: np.ndarray, domega_rad_s2: np.ndarray,
                dt_s: float) -> DriveBasis:
    """The drive of :func:`drive_force` for every time-base correction at once.

    A cubic Hermite interpolant is linear in its values and slopes, so the
    interpolant of the shifted drive ``(theta + omega tau + domega tau^2 / 2,
    omega + domega tau)`` is the sum of three interpolants taken once: a
    fit moves ``tau`` at every step and would otherwise build two splines per
    step (the largest share of a coarsely sampled log's fit). Without
    interpolation (``sub == 1``) the parts are the samples themselves.
    """
    sub = oversampling(float(np.max(omega_rad_s)) if omega_rad_s.size else 0.0, dt_s)
    if sub > 1 and theta_rad.size > 1:
        t = np.arange(theta_rad.size) * dt_s
        tf = np.arange((theta_rad.size - 1) * sub + 1) * (dt_s / sub)
        return DriveBasis(CubicHermiteSpline(t, theta_rad, omega_rad_s)(tf),
                          CubicHermiteSpline(t, omega_rad_s, domega_rad_s2)(tf),
                          CubicHermiteSpline(t, domega_rad_s2, np.zeros(t.size))(tf),
                          np.interp(tf, t, domega_rad_s2), sub)
    return DriveBasis(theta_rad, omega_rad_s, domega_rad_s2, domega_rad_s2, 1)


def lagged_force(machine: Machine, basis: DriveBasis, tau_s: float) -> DriveForce:
    """:func:`drive_force` of the drive shifted by the time-base correction
    ``tau_s`` (s), from its :func:`drive_basis`."""
    th = basis.theta0 + basis.omega1 * tau_s + 0.5 * basis.domega2 * tau_s**2 if tau_s \
        else basis.theta0
    w = basis.omega1 + basis.domega2 * tau_s if tau_s else basis.omega1
    f = drum_force_n(machine, th, w, basis.domega)
    return DriveForce(f, basis.sub, held_force(f))


def drive_force(machine: Machine, theta_rad: np.ndarray, omega_rad_s: np.ndarray,
                domega_rad_s2: np.ndarray, dt_s: float) -> DriveForce:
    """The drum force (N) on the model's internal time grid, the internal steps
    per sample, and the force the hold integrates (see :func:`simulate_drum_accel`)."""
    return lagged_force(machine, drive_basis(theta_rad, omega_rad_s, domega_rad_s2, dt_s), 0.0)


def simulate_drum_accel(machine: Machine, k1: float, c1: float, theta_rad: np.ndarray,
                        omega_rad_s: np.ndarray, domega_rad_s2: np.ndarray,
                        dt_s: float, poles: DrumPoles | None = None,
                        force: DriveForce | None = None) -> np.ndarray:
    """Drum acceleration (m/s^2) of the model driven by the excitation, started
    from the steady state at the first sample.

    The hold's amplitude error grows as ``(omega dt)^4``: for a log sampled
    coarsely against the excitation (200 Hz at 42 Hz) the force is
    interpolated onto a finer grid (``theta`` by cubic Hermite with ``omega`` as
    its slope, ``omega`` with ``domega/dt`` as its slope) and the response
    taken back at the samples. ``poles``: :func:`~pipeline.model.drum_filter.drum_poles`
    at ``k1``, ``c1`` when the caller already has them; ``force``: the result of
    :func:`drive_force` for this drive, likewise (it does not depend on the
    model).
    """
    drive = (drive_force(machine, theta_rad, omega_rad_s, domega_rad_s2, dt_s)
             if force is None else force)
    theta0, omega0 = float(theta_rad[0]), float(omega_rad_s[0])
    poles = drum_poles(machine, k1, c1) if poles is None else poles
    if poles is not None and drive.force_n.size >= 2:
        return drum_accel_from_steady(poles, drive, dt_s, theta0, omega0, machine.m0r_kgm)
    # an overdamped mode: the general modal path
    ss = modal_state_space(machine, k1, c1)
    z0 = steady_state0(machine, k1, c1, theta0, omega0, ss)
    return drum_accel_response(ss, drive.force_n, dt_s / drive.sub, z0=z0, every=drive.sub)
