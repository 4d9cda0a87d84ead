"""From the solved envelope problem to a :class:`K1Fit`: the covariance, the
uncertainty budget by source, the interval and the goodness of fit.

The interval. ``log k1`` carries four parts: the noise (the data rows, with a
t quantile for the effective number of residuals), the tracking (the
time-base prior and the tracker's frequency error near ``omega_n3``), the
sensors (the amplitude scale's prior: drum gain and ``m0r``) and the machine
file's tolerances. They are independent, so their variances add; the 95 %
half-width is ``sqrt((t sigma_noise)^2 + 1.96^2 (sigma_tracking^2 +
sigma_sensors^2 + sigma_machine^2))``.
"""

from __future__ import annotations

import numpy as np
import scipy.stats
from scipy.ndimage import gaussian_filter1d

from pipeline.model import omega_n3

from ..model.priors import Z95
from ..results.fit import K1Fit
from .adequacy import goodness_of_fit
from .budget import machine_sensitivity, row_contributions
from .problem import EnvelopeProblem

#: Correlation time assumed for the tracker's frequency error (s): a crossing
#: of the resonance band longer than this averages part of it out. Set against
#: the end-to-end calibration batch (errors over stated sigma: rms 0.85 at
#: 0.05 s, 0.70 at 0.15 s, with 95 % coverage either way).
TRACK_CORRELATION_S = 0.05
#: Band around ``omega_n3`` whose frequency error moves ``k1`` (fraction).
NEAR_BAND = 0.2


def _covariance(J: np.ndarray, npar: int) -> tuple[np.ndarray, bool]:
    try:
        cov = np.linalg.inv(J.T @ J)
        return cov, bool(np.linalg.matrix_rank(J) == npar)
    except np.linalg.LinAlgError:
        return np.full((npar, npar), np.inf), False


def summarize_fit(prob: EnvelopeProblem, sol, inflation: float, omega_std, noise_var: float,
                  phase_from_drum: bool, t_s: np.ndarray) -> K1Fit:
    """The fit's result at the solved point ``sol`` (a ``least_squares`` result)
    of ``prob`` at its final weight."""
    n, npar = prob.n_data(), prob.npar
    J = sol.jac
    cov, full_rank = _covariance(J, npar)
    track_var, track_cols, track_floor = 0.0, [], 0.0
    if omega_std is not None and full_rank:
        track_var, track_cols, track_floor = _tracking(prob, sol.x, J, cov, omega_std)
    mach = machine_sensitivity(prob, sol.x, J, cov) if full_rank else None
    budget = _budget(prob, J, cov, full_rank, track_var, mach)
    n_eff = n / inflation
    tq = float(scipy.stats.t.ppf(0.975, max(n_eff - npar, 1.0)))
    half = float(np.sqrt((tq * budget["noise"]) ** 2 + (Z95 * budget["tracking"]) ** 2
                         + (Z95 * budget["shared"]) ** 2))
    total = float(np.sqrt(budget["pass"] ** 2 + budget["shared"] ** 2))
    e = sol.fun[:n] * prob.weight
    gof = _goodness(prob, e, J, mach, track_cols, track_floor, noise_var, n_eff)
    k1, c1 = float(np.exp(sol.x[0])), float(np.exp(sol.x[1]))
    i_s, i_l = prob.index("log_scale"), prob.index("lag")
    return K1Fit(
        k1_n_per_m=k1, c1_ns_per_m=c1,
        k1_low_n_per_m=float(np.exp(sol.x[0] - half)) if np.isfinite(half) else np.nan,
        k1_high_n_per_m=float(np.exp(sol.x[0] + half)) if np.isfinite(half) else np.nan,
        k1_rel_std=total,
        lag_correction_s=float(sol.x[i_l]) if i_l is not None else 0.0,
        zeta1=float(c1 / (2.0 * np.sqrt(k1 * prob.machine.m1_kg))),
        n_frames_used=int(n), n_effective=float(n_eff),
        residual_rms_mps2=float(np.sqrt(np.mean(e**2))),
        # an optimum on a bound is no minimum of the data's misfit
        converged=bool(sol.success and full_rank and np.isfinite(total)
                       and not np.any(sol.active_mask[:2])),
        interval_method="jacobian, autocorrelation-corrected, t; amplitude scale, lag and "
                        "tracking priors; machine tolerances"
                        + (", tracking error" if track_var > 0 else "")
                        + (" (phase rebuilt from the drum)" if phase_from_drum else ""),
        segments=tuple((float(t_s[s.i0 + s.idx[0]]), float(t_s[s.i0 + s.idx[-1]]))
                       for s in prob.segs),
        omega_max_rad_s=float(max(np.max(prob.omega[s.i0 + s.idx]) for s in prob.segs)),
        budget=budget,
        scale=prob.scale(sol.x),
        scale_rel_std=float(np.sqrt(max(cov[i_s, i_s], 0.0))) if i_s is not None else 0.0,
        gof_ratio=gof.ratio, gof_limit=gof.limit, noise_rms_mps2=gof.noise_rms_mps2,
        **_c1_scale(cov, i_s, full_rank, mach),
    )


def _budget(prob: EnvelopeProblem, J, cov, full_rank: bool, track_var: float, mach) -> dict:
    """1-sigma of ``log k1`` from each source (``noise``, ``tracking``,
    ``sensors``, ``machine``), their sums per pass (``pass``) and shared by the
    passes of one machine and sensor set (``shared``), and each machine key's."""
    n = prob.n_data()
    var_data, var_priors = (row_contributions(J, cov, n) if full_rank
                            else (np.inf, np.zeros(J.shape[0] - n)))
    prior_names = [nm for nm in prob.names if nm in ("log_scale", "lag")]
    var_prior = dict(zip(prior_names, var_priors, strict=True))
    var_machine = mach.var_log_k1 if mach is not None else 0.0
    budget = {
        "noise": float(np.sqrt(var_data)),
        "tracking": float(np.sqrt(var_prior.get("lag", 0.0) + track_var)),
        "sensors": float(np.sqrt(var_prior.get("log_scale", 0.0))),
        "machine": float(np.sqrt(var_machine)),
    }
    budget["pass"] = float(np.hypot(budget["noise"], budget["tracking"]))
    budget["shared"] = float(np.hypot(budget["sensors"], budget["machine"]))
    if mach is not None:
        budget.update({f"machine:{k}": v for k, v in mach.per_key.items()})
        budget["_d_theta"] = mach.d_theta
    return budget


def _goodness(prob: EnvelopeProblem, e, J, mach, track_cols, track_floor: float,
              noise_var: float, n_eff: float):
    """The goodness of fit of the residuals ``e`` (m/s^2), the machine
    tolerances' and the tracking error's residual columns given to it."""
    n = prob.n_data()
    z_meas = np.concatenate([prob.z_meas[j] for j in prob.active])
    cols = [dr * sigma * prob.weight for sigma, dr in
            (mach.d_theta.values() if mach is not None else ())] + list(track_cols)
    D = np.stack(cols, axis=1) if cols else np.zeros((n, 0))
    return goodness_of_fit(e, z_meas, noise_var, J[:n] * prob.weight, D, n_eff, track_floor)


def _c1_scale(cov: np.ndarray, i_s: int | None, full_rank: bool, mach) -> dict:
    """What the stiffness track takes from the fit: the covariance of
    ``(log c1, log scale)`` and their shifts under each machine tolerance
    (parameter 1 is ``log c1``; without a scale parameter the scale is fixed)."""
    if not full_rank:
        return {}
    idx = [1] + ([i_s] if i_s is not None else [])
    sub = np.zeros((2, 2))
    sub[:len(idx), :len(idx)] = cov[np.ix_(idx, idx)]
    shifts = {} if mach is None else {
        k: (float(dp[1]), float(dp[i_s]) if i_s is not None else 0.0)
        for k, dp in mach.dp.items()}
    k1_shift = {} if mach is None else {k: float(dp[0]) for k, dp in mach.dp.items()}
    return {"c1_scale_cov": sub, "machine_shift": shifts, "k1_machine_shift": k1_shift}


def _tracking(prob: EnvelopeProblem, p, J, cov, omega_std) -> tuple[float, list, float]:
    """Variance of ``log k1`` from the tracker's frequency error, to first
    order; each segment's residual change per standard deviation of it
    (m/s^2), and the envelope's expected change under the stated frequency
    error frame by frame ((m/s^2)^2), for the goodness of fit.

    In each segment the frequency within the band around ``omega_n3`` is taken
    as off by a common relative ``eps`` (a smooth bump over the band): its
    1-sigma is the tracker's relative ``omega_std`` there, reduced by
    ``sqrt(T_corr / T_near)`` for a crossing longer than the error's
    correlation time. ``dp/deps = -(J^T J)^-1 J^T J_eps`` is the optimum's shift.
    """
    h = 1e-4
    wn3 = omega_n3(prob.machine, float(np.exp(p[0])))
    dt = prob.dt
    var, cols, floor = 0.0, [], 0.0
    n = prob.n_data()
    start = 0
    s = prob.scale(p)
    for j in prob.active:
        seg = prob.segs[j]
        w = prob.omega[seg.i0:seg.i1]
        band = (np.abs(w / wn3 - 1.0) <= NEAR_BAND).astype(float)
        m = seg.idx.size
        rel_all = omega_std[seg.i0:seg.i1][seg.idx] / np.maximum(w[seg.idx], 1.0)
        d_all = s * (prob.unscaled(p, j, bump=np.full(w.size, h)) - prob.unscaled(p, j)) / h
        floor += float(np.nansum((d_all * rel_all) ** 2))
        if band.any():
            bump = gaussian_filter1d(band, 0.05 / dt, mode="nearest")
            rel = omega_std[seg.i0:seg.i1][band > 0] / w[band > 0]
            eps = float(np.median(rel)) * min(1.0, np.sqrt(TRACK_CORRELATION_S
                                                            / (band.sum() * dt)))
            j_eps = np.zeros(J.shape[0])
            j_eps[start:start + m] = -s * (prob.unscaled(p, j, bump=h * bump)
                                           - prob.unscaled(p, j)) / h / prob.weight
            dp = -cov @ (J.T @ j_eps)
            var += float(dp[0] ** 2) * eps**2
            cols.append(j_eps[:n] * eps * prob.weight)
        start += m
    return var, cols, floor
