"""Many trials of the drum recursion of :mod:`.drum_filter` at once.

A fit asks for the drum's response at a handful of parameter sets together:
the perturbations of one Jacobian, the candidates of a grid, one perturbed
machine file per tolerance. What costs in one trial is not the recursion (a
compiled filter, some 10 ns a sample) but what surrounds it in Python: the
eigen-decomposition, the hold's coefficients, the start. Here those are
computed for all trials in stacked numpy calls (one ``eig`` and one ``solve``
over a ``(K, 6, 6)`` stack, the coefficients as ``(K, 3)`` arrays), with the
same formulas as the one-trial path, so a trial's response is the same to
rounding. The recursion itself stays one ``scipy.signal.lfilter`` a trial:
a stacked banded triangular solve (BLAS ``ztbsv`` over all trials) and an FFT
convolution were measured slower per trial than the filter.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.signal

from .drum_filter import DriveForce, _parts, foh_coefficients, free_state, third_order_filter
from .machine import Machine


@dataclass(frozen=True)
class PoleSet:
    """The drum transfer of ``K`` trials (see :class:`.drum_filter.DrumPoles`).

    ``poles``, ``residues``: (K, 3) complex (1/s, m/s^2 per N s); ``direct``:
    (K,) the force's direct term (1/kg); ``ok``: (K,) bool, the trial's six
    eigenvalues are three clean conjugate pairs (the rows of the others are
    NaN: they take the general path of :mod:`.time_response`).
    """

    poles: np.ndarray
    residues: np.ndarray
    direct: np.ndarray
    ok: np.ndarray

    def take(self, rows) -> PoleSet:
        """The trials ``rows`` (indices or a mask), as a PoleSet."""
        return PoleSet(self.poles[rows], self.residues[rows], self.direct[rows], self.ok[rows])


def drum_poles_many(machines: Sequence[Machine], k1_n_per_m: np.ndarray,
                    c1_ns_per_m: np.ndarray) -> PoleSet:
    """:func:`.drum_filter.drum_poles` of trial ``i`` at ``machines[i]``,
    ``k1[i]`` (N/m), ``c1[i]`` (N s/m), in one stacked decomposition.

    Examples
    --------
    >>> import numpy as np
    >>> from pipeline.model import Machine
    >>> from pipeline.model.drum_filter import drum_poles
    >>> m = Machine.paper()
    >>> ps = drum_poles_many([m, m], np.array([2e7, 5e7]), np.array([3e4, 6e4]))
    >>> one = drum_poles(m, 5e7, 6e4)
    >>> bool(np.allclose(ps.poles[1], one.poles, rtol=1e-13))
    True
    """
    k1 = np.asarray(k1_n_per_m, float)
    c1 = np.asarray(c1_ns_per_m, float)
    parts = [_parts(m) for m in machines]
    a = np.stack([p.a0 for p in parts])
    b = np.stack([p.b for p in parts])
    force = b[:, 3:].real
    # k1 and c1 enter A in columns 0 and 3, through the force's (real) input column
    a[:, 3:, 0] -= k1[:, None] * force
    a[:, 3:, 3] -= c1[:, None] * force
    lam, vec = np.linalg.eig(a)
    tol = 1e-9 * np.max(np.abs(lam), axis=1)
    # LAPACK returns each complex pair adjacent, the positive imaginary part
    # first: three above the tolerance make three clean pairs (as drum_poles)
    upper = lam.imag > tol[:, None]
    ok = upper.sum(axis=1) == 3
    nan3 = np.full((k1.size, 3), np.nan + 0j)
    poles, residues = nan3.copy(), nan3.copy()
    direct = np.array([p.direct for p in parts])
    if ok.any():
        gains = np.linalg.solve(vec[ok], b[ok][:, :, None])[:, :, 0]
        w = np.stack([p.w0 for p in parts])[ok]
        w[:, 0] += direct[ok] * k1[ok]
        w[:, 3] += direct[ok] * c1[ok]
        out = np.matmul(w[:, None, :], vec[ok])[:, 0, :] * gains
        sel = upper[ok]
        poles[ok] = lam[ok][sel].reshape(-1, 3)
        residues[ok] = 2.0 * out[sel].reshape(-1, 3)
    return PoleSet(poles, residues, direct, ok)


def drum_accel_many(ps: PoleSet, drives: Sequence[DriveForce], dt_s: float,
                    theta0_rad: np.ndarray, omega0_rad_s: np.ndarray,
                    m0r_kgm: np.ndarray) -> list[np.ndarray]:
    """:func:`.drum_filter.drum_accel_from_steady` of each trial (all ``ps.ok``).

    Parameters
    ----------
    ps : PoleSet
        ``K`` trials.
    drives : sequence of DriveForce
        Trial ``i``'s force (N); trials may share one; all on the grid of
        step ``dt_s / sub`` with the same ``sub``.
    dt_s : float
        The log's sample interval (s).
    theta0_rad, omega0_rad_s, m0r_kgm : ndarray (K,)
        Excitation phase (rad) and speed (rad/s) at the first sample, and the
        unbalance (kg m), per trial.

    Returns
    -------
    list of ndarray
        Drum acceleration (m/s^2) at the log's samples, per trial.
    """
    sub = drives[0].sub
    lam, r = ps.poles, ps.residues
    E, g0, g1 = foh_coefficients(lam, dt_s / sub)
    # the one-trial coefficients, written for lists of three, on (K,) columns
    b, a, inv_e = third_order_filter(tuple(E.T), tuple(g0.T), tuple(g1.T), tuple(r.T))
    b, a = np.stack(b, axis=1), np.stack(np.broadcast_arrays(*a), axis=1).astype(complex)
    f0 = np.array([float(d.held_n[0]) for d in drives])
    start = -(r * g1) * f0[:, None]
    w0 = np.asarray(omega0_rad_s, float)
    moving = w0 > 1.0
    if moving.any():
        e = np.exp(1j * np.asarray(theta0_rad, float))[:, None]
        iw = 1j * w0[:, None]
        amp = (np.asarray(m0r_kgm, float) * w0**2)[:, None]
        steady = r * amp * (e / (iw - lam) - np.conj(e) / (-iw - lam)) / 2j
        start = np.where(moving[:, None], start + steady, start)
    zi = free_state(tuple(a.T), tuple(np.stack(inv_e, axis=1).T), tuple(start.T))
    out = []
    for i, d in enumerate(drives):
        y = scipy.signal.lfilter(b[i], a[i], d.held_n, zi=zi[:, i])[0]
        out.append(d.force_n[::sub] * ps.direct[i] - y.real[::sub])
    return out
