"""Speed-pickup lag, estimated from the drum signal over a file's sweeps.

The pickup reads ``p(t) = omega(t - tau) + noise``. Where the drum's response
phase is flat in frequency, the drum's phase rate is ``omega`` itself, so
``p(t_k) = omega_drum(t_k - tau)``: a run-up or run-down shows
``omega_drum - p = tau * domega/dt``; steady stretches carry no information and
do no harm. The response phase is flat only well above the drum-soil
resonance (well below it the drum barely moves and the chassis modes turn the
phase), so only frames above ``ABOVE_PEAK`` times the frequency of the drum's
displacement peak are used. Even there the resonance's phase slope is
``dphi/domega ~ -2 zeta omega_n3 / omega^2``, -1 ms at twice ``omega_n3`` for
``zeta = 0.1`` and -4 ms at 1.5 times, so it is modelled and fitted along
(see :func:`estimate_lag`). A file whose sweeps never pass resonance gives the
lag from their part below it, clear of the chassis modes, where the drum
mode's phase slope grows with speed and its ``omega_n`` is pinned by the drum
amplitude (see :func:`estimate_lag_below`).
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from .drum_frequency import DrumFrequency, PickupSamples

#: Lags searched (s).
LAG_GRID_S = np.arange(0.0, 0.2005, 0.0005)
#: Coarse step of the lag search, in grid steps (2 ms).
COARSE = 4
#: Damping ratios searched for the resonance tail's phase slope.
ZETA_GRID = np.arange(0.0, 0.6001, 0.005)
#: Frames used only above this multiple of the drum-displacement peak frequency.
ABOVE_PEAK = 1.3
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
#: A fit is a measurement only with this many samples and at most this 1-sigma.
MIN_SAMPLES = 20
MAX_LAG_STD_S = 0.005
#: Minimum drum signal-to-noise ratio of a frame used for the lag.
MIN_SNR = 10.0


def phase_slope_s(omega_rad_s: np.ndarray, omega_n_rad_s: float, zeta: np.ndarray) -> np.ndarray:
    """``dphi/domega`` (s) of a one-degree-of-freedom response, ``r = omega/omega_n``.

    ``phi = -atan2(2 zeta r, 1 - r^2)``, so ``dphi/domega =
    -(2 zeta / omega_n) (1 + r^2) / ((1 - r^2)^2 + 4 zeta^2 r^2)``; broadcasts.
    """
    r = omega_rad_s / omega_n_rad_s
    return -(2.0 * zeta / omega_n_rad_s) * (1 + r**2) / ((1 - r**2) ** 2 + 4 * zeta**2 * r**2)


def peak_omega(drum: DrumFrequency, omega_min_rad_s: float) -> float | None:
    """Speed of the drum's displacement peak, the lower of the run-up's and the
    run-down's: a fast sweep drags the peak along, up on a run-up, and on a
    run-down the light-damped ringing can put the largest amplitude above it."""
    w = drum.omega_ref_rad_s
    ok = np.isfinite(drum.omega_rad_s) & (drum.snr > 10.0) & (w > omega_min_rad_s)
    if not ok.any() or w.size < 3:
        return None
    disp = drum.amplitude_mps2 / np.maximum(w, 1e-9) ** 2
    rate = np.gradient(w, drum.t_s)
    peaks = []
    for sign in (1.0, -1.0):
        sel = ok & (sign * rate > 5.0)
        if sel.any():
            peaks.append(float(w[sel][np.argmax(disp[sel])]))
    return float(np.min(peaks)) if peaks else None


def _pairs(drum: DrumFrequency, pickup: PickupSamples, omega_min_rad_s: float,
           band: tuple[float, float] = (ABOVE_PEAK, np.inf)):
    """Usable drum frames and the pickup samples whose whole look-back span
    ``[t - max lag, t]`` lies on usable frames."""
    t = drum.t_s
    w_peak = peak_omega(drum, omega_min_rad_s)
    if t.size < 3 or pickup.t_s.size == 0 or w_peak is None:
        return None
    w_ref = drum.omega_ref_rad_s
    usable = (np.isfinite(drum.omega_rad_s) & (drum.snr > MIN_SNR) & (w_ref > omega_min_rad_s)
              & (w_ref > band[0] * w_peak) & (w_ref < band[1] * w_peak))
    if usable.sum() < 3:
        return None
    dt = t[1] - t[0]
    bad_cum = np.concatenate([[0], np.cumsum(~usable)])
    i_hi = np.floor((pickup.t_s - t[0]) / dt).astype(int) + 1
    i_lo = np.floor((pickup.t_s - LAG_GRID_S[-1] - t[0]) / dt).astype(int)
    inside = (i_lo >= 0) & (i_hi < t.size)
    i_lo, i_hi = np.clip(i_lo, 0, t.size - 1), np.clip(i_hi, 0, t.size - 1)
    good = inside & (bad_cum[i_hi + 1] - bad_cum[i_lo] == 0)
    if not good.any():
        return None
    tf, wf = t[usable], drum.omega_rad_s[usable]
    return tf, wf, np.gradient(wf, tf), pickup.t_s[good], pickup.omega_rad_s[good], w_peak


def estimate_lag(
    drums: list[DrumFrequency],
    pickups: list[PickupSamples],
    omega_min_rad_s: float = 30.0,
    band: tuple[float, float] = (ABOVE_PEAK, np.inf),
    zeta_grid: np.ndarray = ZETA_GRID,
) -> tuple[float, float, float]:
    """Lag of the pickup behind the shaft from all passes of a file.

    The model of a pickup sample ``p_k`` is ``p_k = omega_drum(t_k - tau) -
    dphi/domega * domega/dt``, the drum's resonance tail ``dphi/domega`` that of
    a single mode at the drum's displacement peak with a damping ratio ``zeta``
    fitted along with ``tau`` (a lag and a phase slope constant in frequency
    are indistinguishable; the tail's fall-off with frequency separates them).

    Parameters
    ----------
    drums, pickups : lists, one entry per pass
        Drum frequency readings and pickup samples.
    omega_min_rad_s : float
        Frames below this speed are ignored.

    Returns
    -------
    lag_s, lag_std_s : float
        The least-squares lag (s) over ``LAG_GRID_S`` (refined by a parabola)
        and its 1-sigma from the residual scatter and the sweep rates (the
        damping ratio's uncertainty folded in). When no pass sweeps above its
        resonance, the part of the sweeps below it is used
        (:func:`estimate_lag_below`);
        when nothing is usable (fewer than ``MIN_SAMPLES`` samples, a 1-sigma
        above ``MAX_LAG_STD_S``, or the damping on its bound, as when a drum
        jumping off the soil blurs its own phase) the lag is not observable:
        ``0.0`` and ``nan``.
    zeta : float
        The fitted damping ratio of the tail (a nuisance parameter).
    """
    sets = [p for d, pk in zip(drums, pickups, strict=True)
            if (p := _pairs(d, pk, omega_min_rad_s, band)) is not None]
    lag, lag_std, zeta = _fit(sets, zeta_grid) if sets else (0.0, float("nan"), float("nan"))
    if np.isfinite(lag_std) or band[0] < 1.0:
        return lag, lag_std, zeta
    # no usable sweep above resonance: the part of the sweeps below it, where
    # the drum mode's phase turns too
    return estimate_lag_below(drums, pickups, omega_min_rad_s)


def _fit(sets, zeta_grid: np.ndarray) -> tuple[float, float, float]:
    """Grid least squares of ``(tau, zeta)`` over the pickup samples of ``sets``."""
    keep = [np.ones(s[3].size, bool) for s in sets]
    lag, zeta, sigma, j = 0.05, 0.1, float("nan"), 0
    for _ in range(3):  # least squares, then twice with 4-sigma outliers dropped
        i, j, col = _grid_minimum(sets, keep, lag, zeta_grid)
        lag, zeta = float(LAG_GRID_S[i]), float(zeta_grid[j])
        if 0 < i < LAG_GRID_S.size - 1 and (den := col[i - 1] - 2 * col[i] + col[i + 1]) > 0:
            lag += float(0.5 * (LAG_GRID_S[1] - LAG_GRID_S[0]) * (col[i - 1] - col[i + 1]) / den)
        res_all, jac = [], []
        for (tf, wf, af, tp, wp, wn) in sets:
            tk = tp - lag
            wk, ak = np.interp(tk, tf, wf), np.interp(tk, tf, af)
            res_all.append(wp - wk + phase_slope_s(wk, wn, zeta) * ak)
            dz = 1e-3
            d_tail = -(phase_slope_s(wk, wn, zeta + dz) - phase_slope_s(wk, wn, zeta)) / dz * ak
            jac.append(np.stack([ak, d_tail], axis=1))
        allres = np.concatenate([r[k] for r, k in zip(res_all, keep, strict=True)])
        sigma = 1.4826 * float(np.median(np.abs(allres - np.median(allres)))) + 1e-9
        keep = [np.abs(r) < 4.0 * sigma for r in res_all]
    J = np.concatenate([jj[k] for jj, k in zip(jac, keep, strict=True)])
    if not np.any(J[:, 0]):
        return 0.0, float("nan"), float("nan")
    if 0 < j < zeta_grid.size - 1:
        cov = np.linalg.pinv(J.T @ J) * sigma**2
        lag_std = float(np.sqrt(max(cov[0, 0], 0.0)))
    else:  # zeta on its bound: tau alone
        lag_std = float(sigma / np.sqrt(np.sum(J[:, 0] ** 2)))
    if J.shape[0] < MIN_SAMPLES or lag_std > MAX_LAG_STD_S or (
            zeta_grid.size > 1 and j == zeta_grid.size - 1):
        # too little sweep, or the tail model ran to its bound: not a measurement
        return 0.0, float("nan"), float("nan")
    return lag, lag_std, zeta


def _tails(sets, keep, lag_prev: float, zeta_grid: np.ndarray) -> list[tuple]:
    """Per set: the tail of each damping ratio at the previous lag estimate
    ``lag_prev`` (n_zeta, n) and its sum of squares; the lag grid's searches
    share them."""
    out = []
    for (tf, wf, af, tp, _, wn), k in zip(sets, keep, strict=True):
        tk = tp[k] - lag_prev
        tail = (-phase_slope_s(np.interp(tk, tf, wf)[None, :], wn, zeta_grid[:, None])
                * np.interp(tk, tf, af)[None, :])
        out.append((tail, np.sum(tail**2, axis=1)[None, :]))
    return out


def _sse(sets, keep, tails, lags: np.ndarray, zeta_grid: np.ndarray) -> np.ndarray:
    """Sum of squared pickup residuals over ``lags`` x ``zeta_grid``, with the
    tails of :func:`_tails`."""
    sse = np.zeros((lags.size, zeta_grid.size))
    for (tf, wf, _, tp, wp, _), k, (tail, tail2) in zip(sets, keep, tails, strict=True):
        res = wp[k][None, :] - np.interp(tp[k][None, :] - lags[:, None], tf, wf)
        sse += (np.sum(res**2, axis=1)[:, None] - 2.0 * res @ tail.T + tail2)
    return sse


def _grid_minimum(sets, keep, lag_prev: float, zeta_grid: np.ndarray):
    """Grid minimum ``(i, j)`` of :func:`_sse` over ``LAG_GRID_S`` x ``zeta_grid``
    and the lag column at ``j`` (NaN where not computed), coarse to fine: every
    ``COARSE`` th lag, then the full grid within ``2 COARSE`` steps of the coarse
    minimum. The whole grid is searched when the fine minimum lands on the fine
    window's edge (a second valley), so the result is the full grid's."""
    n = LAG_GRID_S.size
    tails = _tails(sets, keep, lag_prev, zeta_grid)
    coarse = np.arange(0, n, COARSE)
    ic = coarse[np.unravel_index(int(np.argmin(_sse(sets, keep, tails, LAG_GRID_S[coarse],
                                                         zeta_grid))), (coarse.size,
                                                                         zeta_grid.size))[0]]
    fine = np.arange(max(0, ic - 2 * COARSE), min(n, ic + 2 * COARSE + 1))
    sse = _sse(sets, keep, tails, LAG_GRID_S[fine], zeta_grid)
    i_f, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
    if (i_f == 0 and fine[0] > 0) or (i_f == fine.size - 1 and fine[-1] < n - 1):
        fine = np.arange(n)
        sse = _sse(sets, keep, tails, LAG_GRID_S, zeta_grid)
        i_f, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
    col = np.full(n, np.nan)
    col[fine] = sse[:, j]
    return int(fine[i_f]), int(j), col


def _below_sets(drum: DrumFrequency, pickup: PickupSamples, omega_min_rad_s: float):
    """Pairs (as :func:`_pairs`) and amplitude frames of the sub-resonant band."""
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
    p = _pairs(drum, pickup, omega_min_rad_s, (lo / w_peak, hi / w_peak))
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


def pickup_noise_var(pickups: list[PickupSamples]) -> float:
    """Pickup noise variance ((rad/s)^2) from second differences, robustly.

    ``var(p[k+1] - 2 p[k] + p[k-1]) = 6 sigma^2`` for white noise; the median
    ignores the sweeps' curvature; idle readings (exactly 0) are left out.
    Floored at the whole-rpm rounding, 1/12 rpm^2.
    """
    d2 = []
    for p in pickups:
        w = p.omega_rad_s
        if w.size > 3:
            run = (w[:-2] > 0) & (w[1:-1] > 0) & (w[2:] > 0)
            d2.append(np.diff(w, 2)[run])
    floor = (2.0 * np.pi / 60.0) ** 2 / 12.0
    d = np.concatenate(d2) if d2 else np.zeros(0)
    if d.size < 10:
        return floor
    mad = 1.4826 * float(np.median(np.abs(d - np.median(d))))
    return max(mad**2 / 6.0, floor)
