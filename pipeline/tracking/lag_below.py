"""Speed-pickup lag from the part of a file's sweeps below the drum-soil
resonance, for files whose sweeps never pass it (see :mod:`.lag`)."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .drum_frequency import DrumFrequency, PickupSamples
from .lag_model import (
    LAG_GRID_S,
    MAX_LAG_STD_S,
    MIN_SAMPLES,
    MIN_SNR,
    ZETA_GRID,
    peak_omega,
    phase_slope_s,
    sweep_pairs,
)

#: Below resonance: frames above this speed (rad/s), ~2.5 times the upper
#: chassis mode, where the drum mode alone turns the drum's phase ...
BELOW_OMEGA_MIN_RAD_S = 60.0
#: ... and, on a sweep that passes its displacement peak, below this fraction of
#: the peak speed, where the response still follows the sweep quasi-statically.
BELOW_MAX_FRAC_OF_PEAK = 0.8
#: The band must span this ratio of speeds, top over bottom.
BELOW_MIN_SPAN = 1.5
#: Drum-mode frequencies searched below resonance (multiples of the top speed).
OMEGA_N_GRID_FRAC = np.arange(1.02, 3.0001, 0.02)
#: Model error of omega_n from the one-mode amplitude (fraction), propagated.
OMEGA_N_MODEL_FRAC = 0.05
#: Smoothing of the drum reading for the sweep rate below resonance (s).
RATE_SMOOTH_S = 0.1


def _below_sets(drum: DrumFrequency, pickup: PickupSamples, omega_min_rad_s: float):
    """Pairs (as :func:`sweep_pairs`) and amplitude frames of the sub-resonant band."""
    w_ref = drum.omega_ref_rad_s
    ok = np.isfinite(drum.omega_rad_s) & (drum.snr > MIN_SNR)
    w_peak = peak_omega(drum, omega_min_rad_s)
    if w_peak is None or not ok.any():
        return None
    w_top = float(np.max(w_ref[ok]))
    lo = max(omega_min_rad_s, BELOW_OMEGA_MIN_RAD_S)
    # a peak well inside the sweep is the resonance: stay below it
    hi = BELOW_MAX_FRAC_OF_PEAK * w_peak if w_peak < 0.95 * w_top else np.inf
    if hi <= lo:
        return None
    p = sweep_pairs(drum, pickup, omega_min_rad_s, (lo / w_peak, hi / w_peak))
    if p is None:
        return None
    tf, wf, _, tp, wp, _ = p
    # the sweep rate from the drum reading smoothed over RATE_SMOOTH_S: its raw
    # gradient is noise, which the tail (up to ~20 ms here) would fit as signal
    use = np.isin(drum.t_s, tf)
    num = gaussian_filter1d(np.where(use, drum.omega_rad_s, 0.0), RATE_SMOOTH_S / _dt(drum))
    den = gaussian_filter1d(use.astype(float), RATE_SMOOTH_S / _dt(drum))
    with np.errstate(invalid="ignore", divide="ignore"):
        rate = np.gradient(num / den, drum.t_s)[use]
    sel = ok & (w_ref > lo) & (w_ref < hi) & (drum.amplitude_mps2 > 0)
    return (tf, wf, rate, tp, wp), w_ref[sel], np.log(drum.amplitude_mps2[sel]), min(w_top, hi)


def _dt(drum: DrumFrequency) -> float:
    return float(drum.t_s[1] - drum.t_s[0])


def _log_amp_model(w: np.ndarray, wn, zeta) -> np.ndarray:
    """Log drum acceleration of one mode under the unbalance, less its gain:
    ``a ~ omega^4 / |1 - r^2 + 2 i zeta r|``; broadcasts."""
    r = w / wn
    return 4.0 * np.log(w) - 0.5 * np.log((1 - r**2) ** 2 + 4 * zeta**2 * r**2)


def _n_eff_factor(res: np.ndarray) -> float:
    """``n / n_eff`` of a residual series from its lag-1 autocorrelation: the
    drum reading and the amplitude are smooth over frames, not independent."""
    if res.size < 3:
        return 1.0
    r = res - res.mean()
    rho = float(np.clip(np.sum(r[1:] * r[:-1]) / max(np.sum(r * r), 1e-30), 0.0, 0.99))
    return (1 + rho) / (1 - rho)


def estimate_lag_below(
    drums: list[DrumFrequency],
    pickups: list[PickupSamples],
    omega_min_rad_s: float = 30.0,
    zeta_grid: np.ndarray = ZETA_GRID,
) -> tuple[float, float, float]:
    """Pickup lag from the sweeps' part below the drum-soil resonance.

    Below resonance the drum mode's phase ``atan(2 zeta r / (1 - r^2))`` turns
    too, and its slope ``dphi/domega`` grows with ``r``; a lag gives a constant
    ``tau``. Both multiply ``domega/dt``, so only their different dependence on
    ``omega`` separates them, which needs the mode's ``omega_n``: the drum's
    acceleration amplitude, ``~ omega^4 / |1 - r^2 + 2 i zeta r|``, pins it. The
    pickup residuals and the log amplitudes are fitted jointly over
    ``(tau, zeta, omega_n)`` on grids (the gain profiled out), each block
    weighted by its residual variance at the optimum. Frames above ``BELOW_OMEGA_MIN_RAD_S``
    (where the chassis modes are far below) are used, up to the top of the
    sweep or ``BELOW_MAX_FRAC_OF_PEAK`` of a displacement peak inside it.

    Returns
    -------
    lag_s, lag_std_s, zeta : float
        As :func:`estimate_lag`; the 1-sigma from the joint fit's covariance,
        each block's scatter scaled by its correlation over frames. ``0.0``,
        ``nan``, ``nan`` when degenerate: fewer than ``MIN_SAMPLES`` samples,
        ``zeta`` or ``omega_n`` on a grid bound, or a 1-sigma above
        ``MAX_LAG_STD_S``.
    """
    nan = (0.0, float("nan"), float("nan"))
    got = [b for d, pk in zip(drums, pickups, strict=True)
           if (b := _below_sets(d, pk, omega_min_rad_s)) is not None]
    if not got:
        return nan
    sets = [g[0] for g in got]
    wa = np.concatenate([g[1] for g in got])
    la_parts = [g[2] for g in got]
    w_top = max(g[3] for g in got)
    if w_top < BELOW_MIN_SPAN * max(omega_min_rad_s, BELOW_OMEGA_MIN_RAD_S):
        return nan  # too short a stretch of speed to tell the tail's shape from a lag
    wn_grid = OMEGA_N_GRID_FRAC * w_top
    # phase SSE over (wn, tau, zeta): the tail taken at the current lag (as in
    # :func:`_fit`), so each speed's SSE is a matrix product
    cols = []
    for tf, wf, _, tp, wp in sets:
        res = wp[None, :] - np.interp(tp[None, :] - LAG_GRID_S[:, None], tf, wf)
        cols.append((res, np.sum(res**2, axis=1)))
    n_p = sum(c[0].shape[1] for c in cols)
    if n_p < MIN_SAMPLES or wa.size < MIN_SAMPLES:
        return nan
    sse_a = np.zeros((wn_grid.size, zeta_grid.size))
    for m, wn in enumerate(wn_grid):
        for la, (_, wsel) in zip(la_parts, _split(wa, la_parts), strict=True):
            d = la[None, :] - _log_amp_model(wsel[None, :], wn, zeta_grid[:, None])
            sse_a[m] += np.sum((d - d.mean(axis=1, keepdims=True)) ** 2, axis=1)  # own gain
    lag, var_p, var_a = 0.05, None, None
    for _ in range(3):
        sse_p = np.zeros((wn_grid.size, LAG_GRID_S.size, zeta_grid.size))
        for (tf, wf, af, tp, _), (res, ss) in zip(sets, cols, strict=True):
            wk, ak = np.interp(tp - lag, tf, wf), np.interp(tp - lag, tf, af)
            for m, wn in enumerate(wn_grid):
                tail = -phase_slope_s(wk[None, :], wn, zeta_grid[:, None]) * ak[None, :]
                sse_p[m] += ss[:, None] - 2.0 * res @ tail.T + np.sum(tail**2, axis=1)[None, :]
        if var_p is None:
            var_p, var_a = float(np.min(sse_p)) / n_p, float(np.min(sse_a)) / wa.size
        cost = sse_p / var_p + (sse_a / var_a)[:, None, :]
        m, i, j = np.unravel_index(int(np.argmin(cost)), cost.shape)
        var_p, var_a = float(sse_p[m, i, j]) / n_p, float(sse_a[m, j]) / wa.size
        lag = float(LAG_GRID_S[i])
    lag, zeta, wn = float(LAG_GRID_S[i]), float(zeta_grid[j]), float(wn_grid[m])
    if not (0 < m < wn_grid.size - 1 and 0 < j < zeta_grid.size - 1):
        return nan
    c = cost[m, :, j]
    if 0 < i < c.size - 1 and (den := c[i - 1] - 2 * c[i] + c[i + 1]) > 0:
        lag += float(0.5 * (LAG_GRID_S[1] - LAG_GRID_S[0]) * (c[i - 1] - c[i + 1]) / den)
    cov = _below_cov(sets, la_parts, wa, lag, zeta, wn, var_p, var_a)
    lag_std = float(np.sqrt(max(cov[0, 0], 0.0))) if np.all(np.isfinite(cov)) else np.inf
    # the one-mode amplitude misplaces omega_n by a few per cent (the chassis
    # modes, the sweep's drag): the lag's shift over that range is a 1-sigma too
    dm = max(1, int(round(OMEGA_N_MODEL_FRAC * wn / (wn_grid[1] - wn_grid[0]))))
    ends = [float(LAG_GRID_S[np.unravel_index(int(np.argmin(cost[k])), cost[k].shape)[0]])
            for k in (max(m - dm, 0), min(m + dm, wn_grid.size - 1))]
    lag_std = float(np.hypot(lag_std, 0.5 * abs(ends[1] - ends[0])))
    if lag_std > MAX_LAG_STD_S:
        return nan
    return lag, lag_std, zeta


def _split(wa: np.ndarray, parts: list[np.ndarray]):
    """``wa`` cut like ``parts``, as ``(index, piece)``."""
    edges = np.cumsum([0] + [p.size for p in parts])
    return [(k, wa[edges[k]:edges[k + 1]]) for k in range(len(parts))]


def _below_residuals(sets, la_parts, wa, theta, var_p, var_a):
    """Weighted residuals of the sub-resonant joint model at ``theta = (tau,
    zeta, omega_n, log gains...)``, and the raw residual blocks."""
    lag, zeta, wn, gains = theta[0], theta[1], theta[2], theta[3:]
    rp = []
    for tf, wf, af, tp, wp in sets:
        tk = tp - lag
        wk, ak = np.interp(tk, tf, wf), np.interp(tk, tf, af)
        rp.append(wp - wk + phase_slope_s(wk, wn, zeta) * ak)
    ra = [la - _log_amp_model(w, wn, zeta) - g
          for (la, (_, w)), g in zip(zip(la_parts, _split(wa, la_parts), strict=True), gains,
                                     strict=True)]
    rp, ra = np.concatenate(rp), np.concatenate(ra)
    return np.concatenate([rp / np.sqrt(var_p), ra / np.sqrt(var_a)]), rp, ra


def _below_cov(sets, la_parts, wa, lag, zeta, wn, var_p, var_a) -> np.ndarray:
    """Gauss-Newton covariance of ``(tau, zeta, omega_n, gains)``, each
    block's variance scaled by its ``n / n_eff``."""
    gains = [float(np.mean(la - _log_amp_model(w, wn, zeta)))
             for la, (_, w) in zip(la_parts, _split(wa, la_parts), strict=True)]
    theta = np.array([lag, zeta, wn, *gains])
    _, rp, ra = _below_residuals(sets, la_parts, wa, theta, var_p, var_a)
    var_p *= _n_eff_factor(rp)
    var_a *= _n_eff_factor(ra)
    r0, _, _ = _below_residuals(sets, la_parts, wa, theta, var_p, var_a)
    steps = np.array([1e-4, 1e-3, 1e-3 * wn] + [1e-3] * len(gains))
    jac = np.empty((r0.size, theta.size))
    for k, h in enumerate(steps):
        tp_, tm_ = theta.copy(), theta.copy()
        tp_[k] += h
        tm_[k] -= h
        jac[:, k] = (_below_residuals(sets, la_parts, wa, tp_, var_p, var_a)[0]
                     - _below_residuals(sets, la_parts, wa, tm_, var_p, var_a)[0]) / (2 * h)
    return np.linalg.pinv(jac.T @ jac)
