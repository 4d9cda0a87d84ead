"""What the pickup-lag estimates share: the grids, the limits of a
measurement, the one-mode phase slope and the pairing of the drum's
reading with the pickup's samples (:mod:`.lag`, :mod:`.lag_below`)."""

from __future__ import annotations

import numpy as np

from .drum_frequency import DrumFrequency, PickupSamples

#: Lags searched (s).
LAG_GRID_S = np.arange(0.0, 0.2005, 0.0005)
#: Coarse step of the lag search, in grid steps (2 ms).
COARSE = 4
#: Damping ratios searched for the resonance tail's phase slope.
ZETA_GRID = np.arange(0.0, 0.6001, 0.005)
#: Frames used only above this multiple of the drum-displacement peak frequency.
ABOVE_PEAK = 1.3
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


def sweep_pairs(drum: DrumFrequency, pickup: PickupSamples, omega_min_rad_s: float,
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
