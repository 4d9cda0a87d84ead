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
amplitude (see :func:`.lag_below.estimate_lag_below`).
"""

from __future__ import annotations

import numpy as np

from .drum_frequency import DrumFrequency, PickupSamples
from .lag_below import estimate_lag_below
from .lag_model import (
    ABOVE_PEAK,
    COARSE,
    LAG_GRID_S,
    MAX_LAG_STD_S,
    MIN_SAMPLES,
    ZETA_GRID,
    phase_slope_s,
    sweep_pairs,
)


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
            if (p := sweep_pairs(d, pk, omega_min_rad_s, band)) is not None]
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


def _sse(sets, keep, lag_prev: float, lags: np.ndarray, zeta_grid: np.ndarray) -> np.ndarray:
    """Sum of squared pickup residuals over ``lags`` x ``zeta_grid``, the tail
    evaluated at the previous lag estimate ``lag_prev``.

    Each set's tail (n_zeta x n) is made and dropped in turn: held for every
    pass of a long log at once they would grow with it (hundreds of MB at 10 h).
    """
    sse = np.zeros((lags.size, zeta_grid.size))
    for (tf, wf, af, tp, wp, wn), k in zip(sets, keep, strict=True):
        tk = tp[k] - lag_prev
        tail = (-phase_slope_s(np.interp(tk, tf, wf)[None, :], wn, zeta_grid[:, None])
                * np.interp(tk, tf, af)[None, :])  # (n_zeta, n)
        res = wp[k][None, :] - np.interp(tp[k][None, :] - lags[:, None], tf, wf)
        sse += (np.sum(res**2, axis=1)[:, None] - 2.0 * res @ tail.T
                + np.sum(tail**2, axis=1)[None, :])
    return sse


def _grid_minimum(sets, keep, lag_prev: float, zeta_grid: np.ndarray):
    """Grid minimum ``(i, j)`` of :func:`_sse` over ``LAG_GRID_S`` x ``zeta_grid``
    and the lag column at ``j`` (NaN where not computed), coarse to fine: every
    ``COARSE`` th lag, then the full grid within ``2 COARSE`` steps of the coarse
    minimum. The whole grid is searched when the fine minimum lands on the fine
    window's edge (a second valley), so the result is the full grid's."""
    n = LAG_GRID_S.size
    coarse = np.arange(0, n, COARSE)
    ic = coarse[np.unravel_index(int(np.argmin(_sse(sets, keep, lag_prev, LAG_GRID_S[coarse],
                                                         zeta_grid))), (coarse.size,
                                                                         zeta_grid.size))[0]]
    fine = np.arange(max(0, ic - 2 * COARSE), min(n, ic + 2 * COARSE + 1))
    sse = _sse(sets, keep, lag_prev, LAG_GRID_S[fine], zeta_grid)
    i_f, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
    if (i_f == 0 and fine[0] > 0) or (i_f == fine.size - 1 and fine[-1] < n - 1):
        fine = np.arange(n)
        sse = _sse(sets, keep, lag_prev, LAG_GRID_S, zeta_grid)
        i_f, j = np.unravel_index(int(np.argmin(sse)), sse.shape)
    col = np.full(n, np.nan)
    col[fine] = sse[:, j]
    return int(fine[i_f]), int(j), col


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
