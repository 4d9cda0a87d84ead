"""The soil's damping law: how ``c1`` depends on the frequency, and on the
stiffness along the lane.

A viscous dashpot has one ``c1`` at every frequency; a soil with a
frequency-independent loss factor ``eta`` has ``c1 = eta k1 / omega``. Both are
``c1(omega) = c1_ref (omega / omega_ref)^-n`` with ``n`` 0 or 1, ``omega_ref``
the drum-soil resonance ``omega_n3`` where the sweep fit's ``c1`` is found
(the crossing's peak carries it). Rollers operate at 1.5 to 2.6 times
``omega_n3``, so under ``n = 1`` the soil's ``c1`` at the operating speed is
that much lower than the sweep's, and a viscous reading of the same data puts
``k1`` several percent high (8 % at ``eta`` 0.4 and 2e7 N/m on the
low-amplitude paper machine).

- Without the phase pulse the law cannot be told from amplitudes: ``k1`` is
  reported under the viscous law and its interval reaches, on the side it
  lies, the ``k1`` the same data give under ``n = 1`` (:func:`one_sided`);
- with the pulse, the complex soil stiffness ``k1 + i omega c1`` is measured
  at every frame of steady operation and of the sweeps away from resonance,
  and its imaginary part against the frequency gives ``n``
  (:func:`pass_law`). The pulse's delay turns the phase too, but otherwise:
  it adds ``-omega d Re(k1 + i omega c1 + D)`` to the imaginary part, whose
  sign flips across the resonance, where any damping adds on both sides; so
  the two are fitted together (a drum sensor's phase response, a near-delay
  below its cut-off, stays inseparable from the pulse's delay). The law so
  chosen (:func:`pipeline.fit.law_pass.law_name`), the delay is then measured
  from the steady parts under it (:mod:`.pulse_delay`), as for a viscous soil.

Along the lane, without the pulse, ``c1 ~ k1^p`` with ``p`` between 0 (a
contact damping that stays) and :data:`LANE_EXPONENT_MAX` (a damping ratio
that stays): ``k1`` at ``p = 0``, the interval reaching the other end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pipeline.model import drum_dynamic_stiffness, omega_n3

from .adequacy import MODEL_FLOOR

#: The alternative to the viscous law without the pulse: a frequency-independent
#: loss factor (``c1 ~ 1 / omega``).
LAW_ALTERNATIVE_N = 1.0
#: ``c1 ~ k1^p`` along the lane: ``p`` from 0 to this (a constant damping ratio).
LANE_EXPONENT_MAX = 0.5
#: Frames of the sweeps used for the law: this far from ``omega_n3`` (ratio),
#: where the response is quasi-static, and above a floor of the drum's signal.
LAW_BELOW, LAW_ABOVE, LAW_FLOOR = 0.7, 1.4, 0.3
#: Grids of the joint fit: the law's exponent and the pulse delay (s).
N_GRID = np.linspace(-0.5, 1.5, 81)
DELAY_GRID_S = np.linspace(-2.0e-3, 10.0e-3, 1201)
#: Fewest frames on each side of the resonance for a law.
MIN_SIDE = 5


def c1_at(c1_ref: float, omega_rad_s, omega_ref_rad_s: float, n: float):
    """``c1`` (N s/m) at ``omega_rad_s`` under the law of exponent ``n``."""
    if not n or not np.isfinite(omega_ref_rad_s):
        return np.broadcast_to(c1_ref, np.shape(omega_rad_s)).astype(float)
    return c1_ref * (np.asarray(omega_rad_s, float) / omega_ref_rad_s) ** -n


def one_sided(k, low, high, k_alt):
    """``(low, high)`` of ``k`` widened, on the side where ``k_alt`` lies, to
    reach it: the log half-width and the log shift add in quadrature."""
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.nan_to_num(np.log(np.asarray(k_alt, float) / k))
        lo = k * np.exp(-np.hypot(np.log(k / low), np.minimum(s, 0.0)))
        hi = k * np.exp(np.hypot(np.log(high / k), np.maximum(s, 0.0)))
    return lo, hi


@dataclass(frozen=True)
class LawFit:
    """The damping law's exponent and the pulse delay (s) fitted together,
    their 1-sigma, and the passes behind them."""

    n: float
    n_std: float
    delay_s: float
    delay_std_s: float
    n_passes: int = 1


#: Sign of the quadrature in the order tracker's phasors (``sin theta`` is 1).
QUADRATURE = 1.0
#: Least 1-sigma of a pass's exponent: what the quasi-static reading of the
#: sweeps' frames leaves (on the independent simulator's pulse passes, viscous
#: and loss factor 0.2 to 0.4, the exponent came out within 0.15 of the truth).
LAW_N_FLOOR = 0.1


def _chirp(p) -> np.ndarray:
    """The factor taking ``m0r omega^2 / X1`` of a sweep's frame to the force
    over the displacement: the eccentric's tangential force ``-m0r omega'
    cos theta`` and the acceleration's ``i omega' X + 2 i omega X'`` beside
    ``-omega^2 X`` (``X1`` is the order over ``-omega^2``), to first order."""
    if p.t_s.size < 3:
        return np.ones(p.t_s.size, complex)
    w = p.omega_rad_s
    with np.errstate(divide="ignore", invalid="ignore"):
        eps = np.gradient(w, p.t_s) / w**2
        nu = np.gradient(p.x1_m, p.t_s) / p.x1_m / w
    j = 1j * QUADRATURE
    return np.nan_to_num((1 - j * eps) * (1 - j * eps - 2 * j * nu), nan=1.0)


def _gather(pts_list):
    """``(omega, x1, rel_sd, step_weight)`` of the usable frames of ``pts_list``,
    ``x1`` with the sweep's chirp taken out (:func:`_chirp`)."""
    w, x, rel, infl = [], [], [], []
    for p in pts_list:
        ok = p.usable & ~p.lifted & np.isfinite(p.x1_m)
        if not ok.any():
            continue
        kappa = _chirp(p)
        step = float(np.median(np.diff(p.t_s))) if p.t_s.size > 1 else p.resolution_s
        phase = float(np.nan_to_num(p.phase_std_rad))
        w.append(p.omega_rad_s[ok])
        x.append(p.x1_m[ok] / kappa[ok])
        rel.append(np.sqrt((p.noise_m[ok] / np.abs(p.x1_m[ok])) ** 2 + MODEL_FLOOR**2
                           + phase**2))
        # neighbouring frames share the low-pass: one independent per resolution
        infl.append(np.full(ok.sum(), max(1.0, p.resolution_s / step)))
    if not w:
        return None
    return tuple(np.concatenate(v) for v in (w, x, rel, infl))


def pass_law(machine, pts_list, k1_ref: float, scale: float, delay_prior) -> LawFit | None:
    """The law and the pulse delay one pass's pulse-referenced frames give.

    Parameters
    ----------
    machine : pipeline.model.Machine
    pts_list : list of TrackPoints
        Steady and sweep frames, the phase the force's (``phase_absolute``).
    k1_ref : float
        The pass's ``k1`` (N/m): where its resonance lies.
    scale : float
        The sweep fit's amplitude scale.
    delay_prior : (float, float)
        The delay still to take off (s) and its 1-sigma before these data (s).

    Returns
    -------
    LawFit or None
        None with too few frames on either side of the resonance.
    """
    got = _gather(pts_list)
    if got is None:
        return None
    w, x1, rel, infl = got
    wn = omega_n3(machine, k1_ref)
    r = w / wn
    keep = ((r <= LAW_BELOW) & (r >= LAW_FLOOR)) | (r >= LAW_ABOVE)
    if np.count_nonzero(keep & (r < 1)) < MIN_SIDE or np.count_nonzero(keep & (r > 1)) < MIN_SIDE:
        return None
    w, x1, rel, infl = w[keep], x1[keep], rel[keep], infl[keep]
    d = drum_dynamic_stiffness(machine, w)
    z0 = scale * machine.m0r_kgm * w**2 / x1  # the soil and D, before any delay
    # a pulse late by tau: the measured phasor leads by omega tau, taken off
    y = (z0[None, :] * np.exp(1j * np.multiply.outer(DELAY_GRID_S, w)) - d).imag
    var = (np.abs(z0) * rel) ** 2 * infl
    b = w[None, :] * (w[None, :] / wn) ** -N_GRID[:, None]  # (n, frames)
    sbb = (b * b / var).sum(axis=1)  # (n,)
    sby = (y / var) @ b.T  # (delay, n)
    syy = (y * y / var).sum(axis=1)  # (delay,)
    chi2 = syy[:, None] - sby**2 / sbb[None, :]
    mu, sd = delay_prior
    if np.isfinite(sd) and sd > 0:
        chi2 = chi2 + ((DELAY_GRID_S - mu) / sd)[:, None] ** 2
    got = _from_grid(chi2, w.size)
    if got is None:
        return None
    # the model floor in phase, the same at every frame, as in the pulse delay
    floor_d = MODEL_FLOOR / float(np.max(w))
    return LawFit(got.n, max(got.n_std, LAW_N_FLOOR), got.delay_s,
                  math.hypot(got.delay_std_s, floor_d))


def _from_grid(chi2: np.ndarray, n_frames: int) -> LawFit | None:
    """The minimum of ``chi2`` (delay, n) and each parameter's 1-sigma from its
    profile (``chi2 <= min + 1`` times the reduced chi-square, at least 1)."""
    i, j = np.unravel_index(int(np.nanargmin(chi2)), chi2.shape)
    lo = float(chi2[i, j])
    if not np.isfinite(lo) or i in (0, chi2.shape[0] - 1) or j in (0, chi2.shape[1] - 1):
        return None  # on the grid's edge: no minimum of these data
    factor = max(1.0, lo / max(n_frames - 3, 1))
    inside = chi2 <= lo + factor
    d_in = DELAY_GRID_S[inside.any(axis=1)]
    n_in = N_GRID[inside.any(axis=0)]
    step_d, step_n = DELAY_GRID_S[1] - DELAY_GRID_S[0], N_GRID[1] - N_GRID[0]
    return LawFit(float(N_GRID[j]), max(0.5 * float(np.ptp(n_in)), 0.5 * step_n),
                  float(DELAY_GRID_S[i]), max(0.5 * float(np.ptp(d_in)), 0.5 * step_d))


def recording_law(fits: list) -> LawFit | None:
    """The passes' laws and delays pooled by inverse variance, each with the
    larger of its own 1-sigma and the passes' spread over ``sqrt(n)`` (the
    exponent's at least :data:`LAW_N_FLOOR`)."""
    fits = [f for f in fits if f is not None]
    if not fits:
        return None

    def pool(vals, sds):
        v, s = np.asarray(vals, float), np.asarray(sds, float)
        wt = 1.0 / s**2
        mean, sd = float(np.sum(wt * v) / np.sum(wt)), math.sqrt(1.0 / float(np.sum(wt)))
        if v.size > 1:
            sd = max(sd, float(np.std(v, ddof=1)) / math.sqrt(v.size))
        return mean, sd

    n, n_sd = pool([f.n for f in fits], [f.n_std for f in fits])
    d, d_sd = pool([f.delay_s for f in fits], [f.delay_std_s for f in fits])
    # the floor is the reading's own bias, the same in every pass: not averaged
    return LawFit(n, max(n_sd, LAW_N_FLOOR), d, d_sd, len(fits))
