"""Resonance candidates on a measured response curve (first guesses only).

The curve is binned on a uniform ``omega`` grid (median per bin), its local
noise taken as the robust scatter of the bins about a local quadratic, and
peaks kept whose prominence exceeds a multiple of the noise at the peak. Each gets its
frequency, amplitude and half-power width (where the amplitude falls to
``1/sqrt(2)`` of the peak on both sides).

The half-power width is ``2 zeta omega_n`` only for a light, isolated
resonance swept slowly. It is biased for heavy damping (the peak shifts
below ``omega_n`` and flattens, ``1/sqrt(2)`` may never be reached) and for
fast sweeps (the response lags the sweep: the peak moves in the sweep's
direction, drops and widens, differently on run-up and run-down). Treat it as
a starting value for the fit, not a result.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter
from scipy.signal import find_peaks as _scipy_find_peaks
from scipy.signal import savgol_filter

from ..results.spectral import ResonancePeak, ResponseCurve

#: Prominence needed, in units of the curve's noise.
MIN_PROMINENCE_SNR = 6.0
#: Bin width of the omega grid (rad/s).
BIN_RAD_S = 1.0
#: Bins over which the local noise is taken.
NOISE_BINS = 21


def _binned(w: np.ndarray, y: np.ndarray, bin_rad_s: float):
    ok = np.isfinite(w) & np.isfinite(y)
    w, y = w[ok], y[ok]
    if w.size < 5:
        return np.zeros(0), np.zeros(0)
    edges = np.arange(np.floor(w.min()), w.max() + bin_rad_s, bin_rad_s)
    idx = np.digitize(w, edges) - 1
    return _group_median(idx, w), _group_median(idx, y)


def _group_median(groups: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Median of ``x`` within each distinct value of ``groups`` (ascending), as
    ``np.median`` per group, in one sort instead of a call per bin."""
    order = np.lexsort((x, groups))
    g, xs = groups[order], x[order]
    start = np.flatnonzero(np.r_[True, g[1:] != g[:-1]])
    size = np.diff(np.r_[start, g.size])
    lo = start + (size - 1) // 2
    hi = start + size // 2
    return (xs[lo] + xs[hi]) / 2.0


def _crossing(w: np.ndarray, y: np.ndarray, i: int, level: float, step: int) -> float | None:
    j = i
    while 0 <= j + step < y.size:
        if y[j + step] < level:
            y0, y1 = y[j], y[j + step]
            w0, w1 = w[j], w[j + step]
            return float(w0 + (level - y0) * (w1 - w0) / (y1 - y0))
        j += step
    return None


def find_peaks(
    curve: ResponseCurve,
    quantity: str = "a1",
    min_prominence_snr: float = MIN_PROMINENCE_SNR,
    bin_rad_s: float = BIN_RAD_S,
) -> list[ResonancePeak]:
    """Resonance candidates on one response curve.

    Parameters
    ----------
    curve : ResponseCurve
    quantity : str
        ``a1`` (drum, m), ``ax`` (chassis heave, m) or ``aphi`` (pitch, rad).
    min_prominence_snr : float
        Prominence needed, in units of the curve's noise.
    bin_rad_s : float
        Width of the omega bins (rad/s).

    Returns
    -------
    list of ResonancePeak
        Sorted by ``omega``. ``amplitude_m`` is in the quantity's unit (m or
        rad); ``prominence`` is the peak's prominence over the curve's noise
        (dimensionless); ``half_power_width_rad_s`` is None where the curve
        does not fall to ``1/sqrt(2)`` of the peak on both sides.
    """
    y_raw = {"a1": curve.a1_m, "ax": curve.ax_m, "aphi": curve.aphi_rad}[quantity]
    if y_raw is None:
        return []
    w, y = _binned(np.asarray(curve.omega_rad_s), np.asarray(y_raw), bin_rad_s)
    if y.size < 7:
        return []
    # scatter about a local quadratic (a median filter would return a monotone
    # stretch unchanged and see no noise there)
    resid = y - savgol_filter(y, 7, 2, mode="interp")
    # local noise: order-amplitude noise is additive in acceleration, so in
    # displacement it varies along the curve, and relative errors grow at a peak
    noise = 1.4826 * median_filter(np.abs(resid), size=NOISE_BINS, mode="nearest")
    noise = np.maximum(noise, 1e-6 * float(np.max(np.abs(y))) + np.finfo(float).tiny)
    idx, props = _scipy_find_peaks(y, prominence=0.0)
    peaks = []
    for i, prom in zip(idx, props["prominences"], strict=True):
        if prom < min_prominence_snr * noise[i]:
            continue
        level = y[i] / np.sqrt(2.0)
        lo, hi = _crossing(w, y, int(i), level, -1), _crossing(w, y, int(i), level, +1)
        width = None if lo is None or hi is None else hi - lo
        peaks.append(ResonancePeak(curve.direction, float(w[i]), float(y[i]), width,
                                   float(prom / noise[i])))
    return peaks
