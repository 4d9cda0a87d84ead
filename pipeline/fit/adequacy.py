"""Does the model reproduce the pass? The noise the envelopes carry, the
goodness of fit against it, and the run-up and run-down fitted apart.

Noise. The drum's sensor noise is broadband; demodulated at orders 0.75,
1.25, ..., 2.75 (a quarter order from the excitation's lines and from the
half-orders a drum jumping would add) it gives the noise's complex envelope in
a Gaussian band, five estimates per frame.
Its power scales with the band as ``1 / sigma``, so the noise power in the
fit's envelope band follows, and the envelope magnitude's noise variance is
half of it (the component along the signal's phasor). The median over frames
is used (for complex Gaussian noise, ``median |z|^2 = ln 2 E|z|^2``) so that an
engine tone passing through order 1.25 does not inflate it.

Goodness of fit. A machine that departs from its file within the file's
tolerances leaves residuals that are no model failure. So the residuals are
first refitted, to first order, with the fit's parameters free and each
tolerance (machine keys, the tracker's frequency error) under its prior;
what is left, ``chi2 = |(e - J dp - D u) / sigma_e|^2 + |u|^2``, is expected
to be the noise's ``n - p`` plus a floor for the tracker's and the
demodulation's own approximations. Their ratio is near 1 with a spread of
``sqrt(2 / n_eff)``; the limit is set from the noise-only distribution
(``tests/physics/test_k1_honesty.py`` prints it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize

from .envelope import SIGMA_S, envelope_once
from .problem import EnvelopeProblem

#: Orders between the excitation's harmonics and half-orders.
NOISE_ORDERS = (0.75, 1.25, 1.75, 2.25, 2.75)
#: Rejection of the order-1 line at a quarter order: the Gaussian's response at
#: ``0.25 f`` is ``exp(-2 pi^2 sigma^2 (0.25 f)^2)``; 1e-4 needs ``sigma 0.25 f = 0.68``.
_SIGMA_TIMES_OFFSET = 0.7
NOISE_FRAME_S = 0.05
#: Relative floor of the envelope residual (fraction of the envelope): the
#: tracker's phase, the pickup's whole-rpm steps and the demodulation are not
#: exact. On the robustness batch's 110 passes in contact on homogeneous soil
#: (``tests/physics/test_k1_honesty.py``) the goodness-of-fit ratio had a
#: median of 0.85 and a maximum of 35 with a floor of 5e-4, 0.37 and 5.7 with
#: 3e-3; passes whose drum left the soil kept a median of 12, passes on
#: varying soil 21.
MODEL_FLOOR = 3e-3
#: Goodness-of-fit limit: the ratio must exceed ``GOF_MIN`` (above the largest
#: ratio of those sound passes, 5.7) and ``1 + GOF_SIGMAS sqrt(2 / n_eff)``.
GOF_SIGMAS = 4.0
GOF_MIN = 6.0


def envelope_noise_var(t_s, meas, valid, theta, omega, sigma_s: float = SIGMA_S) -> float:
    """Variance of the fit's envelope magnitude from sensor noise ((m/s^2)^2).

    Parameters
    ----------
    t_s, meas, valid, theta, omega : ndarray (n,)
        Drum samples over the pass and the tracked excitation at them.
    sigma_s : float
        The fit envelope's low-pass width (s).

    Returns
    -------
    float
        NaN when no frame is fast enough to separate order 1.25 from order 1.
    """
    rate = 1.0 / float(np.median(np.diff(t_s)))
    fast = omega >= max(0.5 * float(np.nanmax(omega)), 60.0)
    step = max(1, int(round(NOISE_FRAME_S * rate)))
    idx = np.flatnonzero(fast & valid)[::step]
    if idx.size < 8:
        return float("nan")
    w_ref = float(np.min(omega[idx]))
    sigma_n = float(np.clip(_SIGMA_TIMES_OFFSET / (0.25 * w_ref / (2 * np.pi)), 0.02, 0.5))
    half = int(4 * sigma_n * rate) + 1
    idx = idx[(idx >= half) & (idx < t_s.size - half)]
    if idx.size < 8:
        return float("nan")
    x = np.where(valid, meas, 0.0)
    nyquist_ok = [k for k in NOISE_ORDERS
                  if (k + 0.25) * float(np.max(omega[idx])) / (2 * np.pi) < 0.5 * rate]
    if not nyquist_ok:
        return float("nan")
    # every order in one call: the kernel's and the mask's transforms are shared
    a2 = (np.abs(envelope_once(x, valid, rate, theta, idx, sigma_n,
                               orders=np.asarray(nyquist_ok, float))) ** 2).ravel()
    a2 = a2[np.isfinite(a2)]
    if a2.size < 8:
        return float("nan")
    power_n = float(np.median(a2)) / np.log(2.0)
    return 0.5 * power_n * sigma_n / sigma_s


@dataclass(frozen=True)
class GoodnessOfFit:
    """Residuals against what noise and tolerances explain.

    ``ratio`` is ``sum e^2`` over its expectation; ``limit`` the ratio beyond
    which the model does not reproduce the pass.
    """

    ratio: float
    limit: float
    noise_rms_mps2: float

    @property
    def misfit(self) -> bool:
        return bool(np.isfinite(self.ratio) and self.ratio > self.limit)


def goodness_of_fit(e: np.ndarray, z_meas: np.ndarray, noise_var: float, J_data: np.ndarray,
                    D: np.ndarray, n_eff: float, tracker_floor: float = 0.0) -> GoodnessOfFit:
    """The fit's envelope residuals ``e`` (m/s^2) against the noise of the pass,
    after the machine file's tolerances have done what they can.

    Parameters
    ----------
    e : ndarray (n,)
        Measured minus fitted envelope (m/s^2).
    z_meas : ndarray (n,)
        The measured envelope (m/s^2), for the model floor.
    noise_var : float
        The envelope's noise variance measured in the pass ((m/s^2)^2).
    J_data : ndarray (n, p)
        Change of the fitted envelope per unit of each fit parameter (m/s^2).
    D : ndarray (n, k)
        Change of the fitted envelope per standard deviation of each tolerance
        (machine keys, the tracker's frequency error) (m/s^2).
    n_eff : float
        Effective number of independent residuals.
    tracker_floor : float
        Expected sum of squares ((m/s^2)^2) of the envelope's change under the
        tracker's stated frequency uncertainty, frame by frame.

    Returns
    -------
    GoodnessOfFit
        ``ratio`` is ``min ||(e - J dp - D u) / sigma||^2 + ||u||^2`` (the fit's
        parameters free, the tolerances under their priors, to first order)
        over its expectation under the model, ``n - p`` plus the model floor.
    """
    n, p = J_data.shape
    if not np.isfinite(noise_var) or noise_var <= 0 or n <= p:
        return GoodnessOfFit(float("nan"), float("nan"), float("nan"))
    sig = float(np.sqrt(noise_var))
    k = D.shape[1]
    A = np.vstack([np.hstack([J_data, D]) / sig,
                   np.hstack([np.zeros((k, p)), np.eye(k)])])
    b = np.concatenate([e / sig, np.zeros(k)])
    ok = np.all(np.isfinite(A), axis=0)
    x = np.zeros(A.shape[1])
    if ok.any():
        x[ok] = np.linalg.lstsq(A[:, ok], b, rcond=None)[0]
    chi2 = float(np.sum((b - A @ x) ** 2))
    floor = (float(np.sum((MODEL_FLOOR * np.nan_to_num(z_meas)) ** 2)) + tracker_floor) \
        / noise_var
    ratio = chi2 / ((n - p) + floor)
    limit = max(GOF_MIN, 1.0 + GOF_SIGMAS * np.sqrt(2.0 / max(n_eff - p, 1.0)))
    return GoodnessOfFit(ratio, float(limit), sig)


@dataclass(frozen=True)
class SegmentFit:
    """``k1`` of one sweep segment alone: value, 1-sigma of ``log k1`` from its
    data and priors, and the shift per unit of each machine tolerance."""

    k1_n_per_m: float
    log_std: float
    dlogk1_dtheta: dict


def segment_fit(prob: EnvelopeProblem, p0: np.ndarray, j: int, bounds, d_theta: dict,
                joint=None) -> SegmentFit | None:
    """Refit segment ``j`` alone from the joint optimum ``p0``.

    The time-base correction and the scale keep their priors, so a single
    segment stays determined; the result's ``dlogk1_dtheta`` lets the
    comparison of the two ends carry the part of the machine tolerances that
    does not move both alike. ``joint``: the joint solve's ``(jac, fun)`` at
    ``p0``, whose rows of this segment give the solve a Gauss-Newton start
    (one model evaluation and Jacobian fewer, typically).
    """
    n_before = sum(prob.segs[i].idx.size for i in prob.active if i < j)
    m = prob.segs[j].idx.size
    n_all = prob.n_data()
    lo, hi, xs = bounds
    start = np.clip(p0, np.add(lo, 1e-9), np.subtract(hi, 1e-9))
    if joint is not None:
        rows = np.r_[n_before:n_before + m, n_all:len(joint[1])]
        step = np.linalg.lstsq(joint[0][rows], -joint[1][rows], rcond=None)[0]
        if np.all(np.isfinite(step)):
            start = np.clip(start + step, np.add(lo, 1e-9), np.subtract(hi, 1e-9))
    saved = prob.active
    prob.active = [j]
    try:
        sol = scipy.optimize.least_squares(
            prob.residuals, start,
            bounds=(lo, hi), x_scale=xs, diff_step=1e-6, method="trf", xtol=1e-6,
            ftol=1e-10, max_nfev=60)
        J = sol.jac
        cov = np.linalg.inv(J.T @ J)
    except (np.linalg.LinAlgError, ValueError):
        return None
    finally:
        prob.active = saved
    if not (sol.success and np.isfinite(cov[0, 0])) or np.any(sol.active_mask[:2]):
        return None
    d = {}
    for key, (sigma, dr) in d_theta.items():
        rows = np.zeros(J.shape[0])
        rows[:m] = dr[n_before:n_before + m]
        d[key] = (sigma, float(-(cov @ (J.T @ rows))[0]))
    return SegmentFit(float(np.exp(sol.x[0])), float(np.sqrt(max(cov[0, 0], 0.0))), d)


def ends_agreement(up: SegmentFit, down: SegmentFit) -> float:
    """``|log k1_up - log k1_down|`` over its standard deviation: both segments'
    own uncertainty, and the machine tolerances' effect on their difference."""
    var = up.log_std**2 + down.log_std**2
    for key, (sigma, a) in up.dlogk1_dtheta.items():
        b = down.dlogk1_dtheta.get(key, (sigma, 0.0))[1]
        var += ((a - b) * sigma) ** 2
    return float(abs(np.log(up.k1_n_per_m / down.k1_n_per_m)) / np.sqrt(var)) if var > 0 \
        else float("inf")
