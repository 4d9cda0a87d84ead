"""Steady-state response to the eccentric force ``F = m0r omega^2 sin(omega t)``.

Convention: every coordinate is ``Im(X exp(i omega t))``; the complex amplitude
``X`` solves ``(K - omega^2 M + i omega C) X = [m0r omega^2, 0, 0]``. With no
damping ``X`` is real and signed, as the paper's ``A1, Ax, Aphi`` (eq. 28-30).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .machine import Machine
from .matrices import damping_matrix, mass_matrix, stiffness_matrix


@dataclass(frozen=True)
class SteadyResponse:
    """Complex displacement amplitudes over ``omega``.

    Attributes
    ----------
    omega_rad_s : ndarray, shape (n,)
    x1_m, x_m : ndarray, complex, shape (n,)
        Drum and chassis heave (m).
    phi_rad : ndarray, complex, shape (n,)
        Chassis pitch (rad).
    """

    omega_rad_s: np.ndarray
    x1_m: np.ndarray
    x_m: np.ndarray
    phi_rad: np.ndarray
    a_m: float
    b_m: float

    @property
    def q(self) -> np.ndarray:
        """Shape (n, 3): ``[x1, x, phi]``."""
        return np.stack([self.x1_m, self.x_m, self.phi_rad], axis=-1)

    @property
    def u_front_m(self) -> np.ndarray:
        """Front frame point I2, ``x - a phi`` (m)."""
        return self.x_m - self.a_m * self.phi_rad

    @property
    def u_rear_m(self) -> np.ndarray:
        """Rear frame point I3, ``x + b phi`` (m)."""
        return self.x_m + self.b_m * self.phi_rad

    def accel(self, point: str) -> np.ndarray:
        """Complex acceleration amplitude (m/s^2) at ``drum``, ``front`` or ``rear``."""
        u = {"drum": self.x1_m, "front": self.u_front_m, "rear": self.u_rear_m}[point]
        return -(self.omega_rad_s**2) * u

    @property
    def isolation_pct(self) -> np.ndarray:
        """``100 (1 - |x| / |x1|)``: the contract's isolation degree (NaN at rest)."""
        x1 = np.abs(self.x1_m)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(x1 > 0, 100.0 * (1.0 - np.abs(self.x_m) / x1), np.nan)


def steady_response(
    machine: Machine,
    k1_n_per_m: float,
    omega_rad_s: np.ndarray | float,
    c1_ns_per_m: float = 0.0,
    m0r_kgm: float | None = None,
) -> SteadyResponse:
    """Complex amplitudes of ``x1``, ``x``, ``phi`` at each ``omega``.

    Vectorized: one batched 3x3 solve for all frequencies.

    Parameters
    ----------
    machine : Machine
    k1_n_per_m : float
        Soil stiffness (N/m).
    omega_rad_s : array_like
        Excitation circular frequencies (rad/s).
    c1_ns_per_m : float, optional
        Soil viscous damping (N s/m). Mount and tyre damping come from ``machine``.
    m0r_kgm : float, optional
        Eccentric moment override (kg m); default ``machine.m0r_kgm``.

    Examples
    --------
    >>> import numpy as np
    >>> from pipeline.model import Machine, steady_response
    >>> r = steady_response(Machine.paper(), 6e7, np.array([0.0, 400.0]))
    >>> np.round(np.abs(r.x1_m) * 1e3, 3)   # drum amplitude (mm)
    array([0.   , 1.236])
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    m0r = machine.m0r_kgm if m0r_kgm is None else float(m0r_kgm)
    M = mass_matrix(machine)
    K = stiffness_matrix(machine, k1_n_per_m)
    C = damping_matrix(machine, c1_ns_per_m)
    Z = K[None] - (w**2)[:, None, None] * M[None] + 1j * w[:, None, None] * C[None]
    rhs = np.zeros((w.size, 3), dtype=complex)
    rhs[:, 0] = m0r * w**2
    X = np.linalg.solve(Z, rhs[..., None])[..., 0]
    if not C.any():
        X = X.real.astype(complex)
    return SteadyResponse(w, X[:, 0], X[:, 1], X[:, 2], machine.a_m, machine.b_m)


def cramer_amplitudes(
    machine: Machine, k1_n_per_m: float, omega_rad_s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undamped ``A1, Ax, Aphi`` by the paper's Cramer expressions (eq. 26-30).

    With the corrected coefficients: ``a13 = +a k2`` (as in eq. 14, not the
    ``-a k2`` printed in eq. 26). Kept for cross-checking :func:`steady_response`.
    """
    m = machine
    w2 = np.asarray(omega_rad_s, dtype=float) ** 2
    k1, k2, k3, a, b = k1_n_per_m, m.k2_n_per_m, m.k3_n_per_m, m.a_m, m.b_m
    a11 = k1 + k2 - m.m1_kg * w2
    a22 = k2 + k3 - m.m2_kg * w2
    a33 = a**2 * k2 + b**2 * k3 - m.m3_kgm2 * w2
    a12 = -k2
    a13 = a * k2
    a23 = -a * k2 + b * k3 - m.m23_kgm * w2
    D = a11 * a22 * a33 + 2 * a12 * a13 * a23 - a11 * a23**2 - a22 * a13**2 - a33 * a12**2
    F0 = m.m0r_kgm * w2
    A1 = (a22 * a33 - a23**2) * F0 / D
    Ax = (a13 * a23 - a12 * a33) * F0 / D
    Aphi = (a12 * a23 - a13 * a22) * F0 / D
    return A1, Ax, Aphi



def drum_dynamic_stiffness(machine: Machine, omega_rad_s: np.ndarray | float) -> np.ndarray:
    """Dynamic stiffness of the drum on its mounts and chassis, the soil left out (N/m).

    The soil spring acts on ``x1`` alone, so the drum's receptance
    ``H11 = X1 / F`` of the whole model is ``1 / (k1 + i omega c1 + D(omega))``
    with ``D`` this function: ``k1`` and ``c1`` follow from a measured ``H11``
    in closed form (the stiffness track, :mod:`pipeline.fit.track`).

    Parameters
    ----------
    machine : Machine
        Mount and tyre damping come from it.
    omega_rad_s : array_like
        Excitation circular frequencies (rad/s), > 0.

    Returns
    -------
    ndarray, complex
        ``D(omega)`` (N/m); about ``-m1 omega^2`` well above the chassis modes.

    Examples
    --------
    >>> import numpy as np
    >>> from pipeline.model import Machine, drum_dynamic_stiffness, steady_response
    >>> m, w = Machine.paper(), np.array([264.0])
    >>> x1 = steady_response(m, 2e7, w).x1_m
    >>> bool(np.allclose(m.m0r_kgm * w**2 / x1 - drum_dynamic_stiffness(m, w), 2e7))
    True
    """
    w = np.atleast_1d(np.asarray(omega_rad_s, dtype=float))
    M = mass_matrix(machine)
    K = stiffness_matrix(machine, 0.0)
    C = damping_matrix(machine, 0.0)
    def z(i: int, j: int) -> np.ndarray:
        return K[i, j] - w**2 * M[i, j] + 1j * w * C[i, j]

    # D is the Schur complement of the chassis block, z11 - z1c Zcc^-1 zc1, with
    # the 2x2 inverse written out: a batched solve costs microseconds a frequency
    z22, z23, z32, z33 = z(1, 1), z(1, 2), z(2, 1), z(2, 2)
    z21, z31 = z(1, 0), z(2, 0)
    det = z22 * z33 - z23 * z32
    return z(0, 0) - (z(0, 1) * (z33 * z21 - z23 * z31) + z(0, 2) * (z22 * z31 - z32 * z21)) / det
