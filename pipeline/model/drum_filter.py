"""The drum acceleration's response to the drum force as one recursion, built
straight from the machine file for a fit that builds thousands of them.

The fit needs, for each trial ``(k1, c1)``, the drum sensor's output alone: the
model's poles, their residues in the drum acceleration and the force's direct
term, ``H(s) = d - sum_m r_m / (s - lambda_m)`` over one pole of each complex
conjugate pair (``r_m`` counts the pair twice, and the real part is taken).
:class:`~pipeline.model.time_response.ModalStateSpace` carries the whole state
(eigenvectors, matrices) for any output and any start; here what does not
depend on ``k1`` and ``c1`` is built once per machine file, the trial's system
matrix is two column updates of it (``k1`` and ``c1`` enter ``K`` and ``C`` at
``[0, 0]`` alone), and the start from the steady state is written with the
residues, so no eigenvector solve is needed for it. The recursion and its
coefficients are the same as ``ModalStateSpace``'s drum path (first-order hold
per mode, the fourth-order force correction, the three modes as one
third-order filter), to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.signal
from scipy.linalg.lapack import zgesv

from .machine import Machine
from .matrices import damping_matrix, mass_matrix, sensor_matrix, stiffness_matrix

#: Machine files whose fixed parts are kept (a fit's tolerance budget makes a
#: dozen perturbed files per pass).
_PARTS_KEPT = 64


def foh_coefficients(lam: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold step: ``eta+ = E eta + g0 F[n] + g1 F[n+1]``."""
    lh = lam * dt_s
    E = np.exp(lh)
    em1 = np.expm1(lh)
    # g1 = (E - 1 - lh) / (lam^2 dt); series for small |lh| avoids cancellation
    small = np.abs(lh) < 1e-3
    g1 = np.where(
        small,
        dt_s * (0.5 + lh / 6.0 + lh**2 / 24.0),
        (em1 - lh) / np.where(small, 1.0, lam**2 * dt_s),
    )
    g_total = np.where(small, dt_s * (1.0 + lh / 2.0 + lh**2 / 6.0), em1 / np.where(small, 1.0, lam))
    return E, g_total - g1, g1


def held_force(f: np.ndarray, smooth_force: bool = True) -> np.ndarray:
    """The force the hold integrates: ``F - h^2 F'' / 12`` (the second
    difference over 12, as in Numerov's method) when ``smooth_force``."""
    if smooth_force and f.size >= 3:
        d2 = np.empty_like(f)
        d2[1:-1] = f[2:] - 2.0 * f[1:-1] + f[:-2]
        d2[0], d2[-1] = d2[1], d2[-2]
        return f - d2 / 12.0
    return f


def foh_scalar(lam: complex, dt_s: float) -> tuple[complex, complex, complex]:
    """:func:`foh_coefficients` of one eigenvalue, in Python scalars: a fit
    needs them for three poles at a time, where numpy's per-call cost is
    most of the work. ``expm1`` is written as numpy computes it for complex
    arguments."""
    lh = lam * dt_s
    x, y = lh.real, lh.imag
    ex = math.exp(x)
    E = complex(ex * math.cos(y), ex * math.sin(y))
    em1 = complex(math.expm1(x) * math.cos(y) - 2.0 * math.sin(0.5 * y) ** 2, ex * math.sin(y))
    if abs(lh) < 1e-3:
        g1 = dt_s * (0.5 + lh / 6.0 + lh * lh / 24.0)
        g_total = dt_s * (1.0 + lh / 2.0 + lh * lh / 6.0)
    else:
        g1 = (em1 - lh) / (lam * lam * dt_s)
        g_total = em1 / lam
    return E, g_total - g1, g1


def third_order_filter(E, g0, g1, r):
    """Three first-order modes ``r_m (g1_m + g0_m z^-1) / (1 - E_m z^-1)`` summed
    as one filter ``b / a`` (lists of four), and ``1 / E_m`` for :func:`free_state`.

    With three complex poles (one of each conjugate pair) the polynomial form
    keeps the modal sum to about 1e-11 of the response; the real sixth-order
    form over both halves of each pair would lose about 1e-7, so it is not used.
    The coefficients are written out for three poles rather than built by
    ``np.poly``: a fit builds one for most of its simulations.
    """
    e0, e1, e2 = E
    e_sum, e_prod = e0 + e1 + e2, e0 * e1 * e2
    a = [1.0, -e_sum, e0 * e1 + e0 * e2 + e1 * e2, -e_prod]
    b = [0j, 0j, 0j, 0j]
    for m in range(3):
        # (g1 + g0 z^-1)(1 - S z^-1 + P z^-2), S and P of the two other poles
        S, P = e_sum - E[m], e_prod / E[m]
        rg1, rg0 = r[m] * g1[m], r[m] * g0[m]
        b[0] += rg1
        b[1] += rg0 - rg1 * S
        b[2] += rg1 * P - rg0 * S
        b[3] += rg0 * P
    return b, a, [1.0 / e for e in E]


def free_state(a, inv_e, c) -> np.ndarray:
    """The transposed direct form's state whose free output is ``sum_m c_m E_m^n``.

    Past outputs ``y[-q] = sum_m c_m E_m^-q`` (no past input) give
    ``zi[i] = -sum_{k>i} a_k y[i-k]``.
    """
    y1 = y2 = y3 = 0j
    for cm, im in zip(c, inv_e, strict=True):
        p = cm * im
        y1 += p
        p *= im
        y2 += p
        y3 += p * im
    return np.array([-(a[1] * y1 + a[2] * y2 + a[3] * y3), -(a[2] * y1 + a[3] * y2), -a[3] * y1])


@dataclass(frozen=True)
class _MachineParts:
    """What the trials of one machine file share: ``A(k1, c1) = A0 - k1 B e_0^T
    - c1 B e_3^T``, the drum output row ``w(k1, c1) = w0 + direct (k1 e_0 + c1 e_3)``."""

    a0: np.ndarray  # (6, 6)
    b: np.ndarray  # (6,) complex, the force's input column
    w0: np.ndarray  # (6,)
    direct: float


def _parts(machine: Machine, cache: dict = {}) -> _MachineParts:  # noqa: B006 (the cache)
    hit = cache.get(machine)
    if hit is not None:
        return hit
    m_inv = np.linalg.inv(mass_matrix(machine))
    k0, c0 = stiffness_matrix(machine, 0.0), damping_matrix(machine, 0.0)
    a0 = np.zeros((6, 6))
    a0[:3, 3:] = np.eye(3)
    a0[3:, :3] = -m_inv @ k0
    a0[3:, 3:] = -m_inv @ c0
    b = np.zeros(6, complex)
    b[3:] = m_inv[:, 0]
    # drum = sensors[0] . qddot = row[0] F - row (K q + C qdot)
    row = sensor_matrix(machine)[0] @ m_inv
    parts = _MachineParts(a0, b, np.concatenate([row @ k0, row @ c0]), float(row[0]))
    if len(cache) >= _PARTS_KEPT:
        cache.clear()
    cache[machine] = parts
    return parts


@dataclass(frozen=True)
class DrumPoles:
    """The drum acceleration's transfer from the drum force (see the module).

    ``poles``: three complex poles (1/s), one of each conjugate pair;
    ``residues``: theirs, weighted twice; ``direct``: the force's direct
    term (1/kg).
    """

    poles: tuple[complex, complex, complex]
    residues: tuple[complex, complex, complex]
    direct: float
    _filters: dict = field(init=False, default_factory=dict, compare=False, repr=False)

    def filter(self, dt_s: float):
        """``(b, a, r g1, 1 / E)`` of the recursion at step ``dt_s``, kept per step."""
        key = float(dt_s)
        hit = self._filters.get(key)
        if hit is None:
            E, g0, g1 = zip(*(foh_scalar(lam, key) for lam in self.poles), strict=True)
            b, a, inv_e = third_order_filter(E, g0, g1, self.residues)
            r_g1 = [r * g for r, g in zip(self.residues, g1, strict=True)]
            hit = self._filters[key] = (np.array(b), np.array(a, complex), r_g1, inv_e)
        return hit


def drum_poles(machine: Machine, k1_n_per_m: float, c1_ns_per_m: float) -> DrumPoles | None:
    """:class:`DrumPoles` of the model at ``(k1, c1)``; None unless its six
    eigenvalues are three clean complex conjugate pairs (an overdamped mode
    takes the general path of :mod:`.time_response`).

    Examples
    --------
    Undamped, the poles are the natural frequencies of the symmetric
    eigenproblem (:func:`pipeline.model.natural_modes`):

    >>> import numpy as np
    >>> from pipeline.model import Machine, natural_modes
    >>> p = drum_poles(Machine.paper(), 2e7, 0.0)
    >>> omega = np.sort([lam.imag for lam in p.poles])
    >>> bool(np.allclose(omega, natural_modes(Machine.paper(), 2e7).omega_n_rad_s, rtol=1e-12))
    True
    """
    parts = _parts(machine)
    k1, c1 = float(k1_n_per_m), float(c1_ns_per_m)
    # k1 and c1 enter A in columns 0 and 3, through the force's (real) input column
    force = parts.b[3:].real
    a = parts.a0.copy()
    a[3:, 0] -= k1 * force
    a[3:, 3] -= c1 * force
    lam, vec = np.linalg.eig(a)
    lam_list = lam.tolist()
    tol = 1e-9 * max(abs(v) for v in lam_list)
    # LAPACK returns each complex pair adjacent, the positive imaginary part
    # first and its exact conjugate after it: three above the tolerance make
    # three clean pairs
    upper = [j for j, v in enumerate(lam_list) if v.imag > tol]
    if len(upper) != 3:
        return None
    # numpy.linalg.solve's LAPACK routine, without its per-call checks
    _, _, gains, info = zgesv(vec, parts.b)
    if info != 0:
        raise np.linalg.LinAlgError("Singular matrix")
    w = parts.w0.copy()
    w[0] += parts.direct * k1
    w[3] += parts.direct * c1
    out = ((w @ vec) * gains).tolist()
    return DrumPoles(tuple(lam_list[j] for j in upper), tuple(2.0 * out[j] for j in upper),
                     parts.direct)


class DriveForce(NamedTuple):
    """A drum force on the model's time grid: samples (N), internal steps per
    log sample, and the force the hold integrates (:func:`held_force`)."""

    force_n: np.ndarray
    sub: int
    held_n: np.ndarray


def drum_accel_from_steady(poles: DrumPoles, drive: DriveForce, dt_s: float, theta0_rad: float,
                           omega0_rad_s: float, m0r_kgm: float) -> np.ndarray:
    """Drum acceleration (m/s^2) at the log's samples, started from the steady
    response to ``m0r omega0^2 sin(theta)`` at the first sample (at rest when
    ``omega0 <= 1`` rad/s).

    The steady modal coordinate of a pole is ``g F0 (e^{i theta0} / (i omega0 -
    lambda) - e^{-i theta0} / (-i omega0 - lambda)) / 2i``; its weight in the
    output times ``g`` is the residue, so the start needs no eigenvectors.

    Parameters
    ----------
    poles : DrumPoles
    drive : DriveForce
        The force on the internal grid of step ``dt_s / drive.sub``.
    dt_s : float
        The log's sample interval (s).
    theta0_rad, omega0_rad_s : float
        Excitation phase (rad) and speed (rad/s) at the first sample.
    m0r_kgm : float
        The unbalance (kg m).
    """
    b, a, r_g1, inv_e = poles.filter(dt_s / drive.sub)
    f = drive.held_n
    f0 = float(f[0])
    start = [-x * f0 for x in r_g1]
    if omega0_rad_s > 1.0:
        e = complex(math.cos(theta0_rad), math.sin(theta0_rad))
        iw, amp = 1j * omega0_rad_s, m0r_kgm * omega0_rad_s**2
        start = [c + r * amp * (e / (iw - lam) - e.conjugate() / (-iw - lam)) / 2j
                 for c, r, lam in zip(start, poles.residues, poles.poles, strict=True)]
    y = scipy.signal.lfilter(b, a, f, zi=free_state(a, inv_e, start))[0]
    every = drive.sub
    return drive.force_n[::every] * poles.direct - y.real[::every]
