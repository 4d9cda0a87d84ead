"""The drum's response at the stiffness track's points: the order tracker's
order-1 amplitude in steady operation, every :data:`~pipeline.fit.track.TRACK_STEP_S`."""

from __future__ import annotations

import numpy as np

from .track import TRACK_STEP_S, TrackPoints

#: ``sigma_t = GAUSS_3DB / f_3dB`` for a Gaussian low-pass (s, Hz).
GAUSS_3DB = float(np.sqrt(np.log(np.sqrt(2.0)) / (2.0 * np.pi**2)))
#: Full width at half height of a Gaussian over its ``sigma``.
FWHM_PER_SIGMA = 2.0 * np.sqrt(2.0 * np.log(2.0))
#: Steady frames closer than this many kernel widths to a sweep still carry
#: the sweep's transient response through the low-pass: left out.
EDGE_SIGMAS = 2.5


def track_points(orders, excitation, steady, indicators=None,
                 step_s: float = TRACK_STEP_S) -> TrackPoints | None:
    """Points of the track in the pass's steady operation.

    Parameters
    ----------
    orders : pipeline.results.tracking.OrderAmplitudes
        On the excitation's frames.
    excitation : pipeline.results.tracking.Excitation
    steady : (float, float) or None
        The pass's steady window (s).
    indicators : pipeline.results.spectral.Indicators, optional
        Its ``liftoff`` frames mark points without contact.
    step_s : float
        Spacing of the points (s).

    Returns
    -------
    TrackPoints or None
        None without a steady window, orders or frames in it.
    """
    if orders is None or excitation is None or steady is None:
        return None
    t = np.asarray(orders.t_s, float)
    if t.size < 2:
        return None
    sigma_t = GAUSS_3DB / orders.bandwidth_hz
    edge = EDGE_SIGMAS * sigma_t
    inside = np.flatnonzero((t >= steady[0] + edge) & (t <= steady[1] - edge))
    if inside.size == 0:
        return None
    stride = max(1, int(round(step_s / float(np.median(np.diff(t))))))
    idx = inside[::stride]
    w = np.asarray(excitation.omega_rad_s, float)[idx]
    a = orders.drum_mps2[idx, orders.order_index(1.0)]
    with np.errstate(divide="ignore", invalid="ignore"):
        x1 = -a / w**2
        power = orders.drum_noise_power
        noise = np.sqrt(power / 2.0) / w**2 if np.isfinite(power) else np.zeros_like(w)
    usable = (np.asarray(orders.valid, bool)[idx] & np.asarray(excitation.vibrating)[idx]
              & np.isfinite(x1) & (w > 0))
    return TrackPoints(
        t_s=t[idx], x1_m=np.where(usable, x1, np.nan + 0j), omega_rad_s=w,
        omega_std_rad_s=np.nan_to_num(np.asarray(excitation.omega_std_rad_s, float)[idx]),
        usable=usable, lifted=_lifted(indicators, t[idx]), noise_m=noise,
        resolution_s=float(FWHM_PER_SIGMA * sigma_t),
        phase_absolute=bool(excitation.phase_absolute),
        phase_std_rad=float(excitation.phase_std_rad))


def _lifted(indicators, t_s: np.ndarray) -> np.ndarray:
    """Lift-off at the points: the indicator's nearest frame."""
    if indicators is None or indicators.liftoff is None:
        return np.zeros(t_s.size, bool)
    ti = np.asarray(indicators.t_s, float)
    lift = np.asarray(indicators.liftoff, bool)
    if ti.size == 0:
        return np.zeros(t_s.size, bool)
    j = np.clip(np.searchsorted(ti, t_s), 1, ti.size - 1) if ti.size > 1 else np.zeros(
        t_s.size, int)
    if ti.size > 1:
        j = np.where(np.abs(ti[j - 1] - t_s) < np.abs(ti[j] - t_s), j - 1, j)
    return lift[j]
