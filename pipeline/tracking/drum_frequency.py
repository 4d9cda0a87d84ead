"""Instantaneous excitation frequency read from the drum accelerometer.

The drum signal is demodulated at order 1 of a reference phase integrated from
the (uncorrected) speed pickup; the phase rate of the demodulated signal
corrects the reference, ``omega_drum = omega_ref + d arg(z)/dt``. This is the
phase rate of the drum's response, not of the force: across the drum-soil
resonance the response phase turns by about 180 degrees, which adds
``dphi/domega * domega/dt`` to the reading. The tracker weighs it accordingly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.ndimage import gaussian_filter1d

from ..recording import Channel, SpeedSeries
from .demod import demodulate, demodulate_decimated

#: Demodulation width for the frequency reading (s): passes a reference error of
#: a few rad/s (the uncorrected pickup lag times the run-up rate) with < 3 % loss.
DRUM_SIGMA_S = 0.05
#: An order between the excitation's harmonics and half-orders: its demodulated
#: power is the noise floor in the same bandwidth.
NOISE_ORDER = 1.25
#: Width of the noise demodulation (s): three times ``DRUM_SIGMA_S`` so that the
#: order-1 tone, 0.25 omega away, is rejected by > 100 dB above 130 rad/s.
NOISE_SIGMA_S = 0.15


@dataclass(frozen=True)
class PickupSamples:
    """Valid pickup samples of one stretch: times (s) and speed (rad/s)."""

    t_s: np.ndarray
    omega_rad_s: np.ndarray

    @classmethod
    def from_speed(cls, speed: SpeedSeries | None, t0_s: float, t1_s: float) -> PickupSamples:
        if speed is None:
            return cls(np.zeros(0), np.zeros(0))
        s = speed.window(t0_s, t1_s)
        w = np.asarray(s.omega_rad_s, dtype=float)
        ok = np.isfinite(w) & np.isfinite(s.t_s)
        return cls(np.asarray(s.t_s, float)[ok], w[ok])

    def reference(self, t_s: np.ndarray, lag_s: float) -> np.ndarray:
        """Shaft speed at ``t_s`` from the pickup read ``lag_s`` late (rad/s)."""
        if self.t_s.size == 0:
            return np.zeros_like(np.asarray(t_s, float))
        return np.interp(t_s, self.t_s - lag_s, self.omega_rad_s)


@dataclass(frozen=True)
class DrumFrequency:
    """Drum-based frequency reading on the frame grid.

    Attributes
    ----------
    t_s : ndarray
        Frame times (s).
    omega_rad_s : ndarray
        Phase rate of the drum's order-1 component (rad/s); NaN where unreadable.
    var_rad2_s2 : ndarray
        Its noise variance from the local signal-to-noise ratio ((rad/s)^2).
    amplitude_mps2 : ndarray
        Order-1 acceleration amplitude (m/s^2).
    snr : ndarray
        Order-1 amplitude over the noise amplitude in the same bandwidth.
    omega_ref_rad_s : ndarray
        The pickup reference it was demodulated with (rad/s).
    """

    t_s: np.ndarray
    omega_rad_s: np.ndarray
    var_rad2_s2: np.ndarray
    amplitude_mps2: np.ndarray
    snr: np.ndarray
    omega_ref_rad_s: np.ndarray


def drum_reference(drum: Channel, t0_s: float, t1_s: float, f_min_hz: float = 4.0,
                   f_max_hz: float = 120.0, window_s: float = 0.5,
                   hop_s: float = 0.05) -> PickupSamples:
    """A coarse speed reference from the drum alone, for logs without a pickup.

    The strongest spectral line between ``f_min_hz`` and ``f_max_hz`` in short
    Hann windows (the drum's order 1 dominates its spectrum), refined by a
    parabola through the log power of the three bins around it. Windows with
    invalid samples or no line 10 dB above the band's median are dropped.
    """
    piece = drum.window(t0_s, t1_s)
    fs = piece.rate_hz
    n = int(round(window_s * fs))
    hop = max(1, int(round(hop_s * fs)))
    v = piece.values.astype(float)
    ok = (piece.flags == 0) & np.isfinite(v)
    if v.size < n:
        return PickupSamples(np.zeros(0), np.zeros(0))
    starts = np.arange(0, v.size - n + 1, hop)
    idx = starts[:, None] + np.arange(n)[None, :]
    frames = np.where(ok[idx], v[idx], 0.0)
    frames -= frames.mean(axis=1, keepdims=True)
    nfft = 4 * n  # zero padding: bins of a quarter of the resolution
    spec = np.abs(np.fft.rfft(frames * np.hanning(n)[None, :], nfft, axis=1)) ** 2
    f = np.fft.rfftfreq(nfft, 1.0 / fs)
    band = (f >= f_min_hz) & (f <= f_max_hz)
    sb = spec[:, band] + 1e-30
    k = np.argmax(sb, axis=1)
    k = np.clip(k, 1, sb.shape[1] - 2)
    rows = np.arange(sb.shape[0])
    lm, l0, lp = (np.log(sb[rows, k - 1]), np.log(sb[rows, k]), np.log(sb[rows, k + 1]))
    den = lm - 2.0 * l0 + lp
    shift = np.where(den < 0, 0.5 * (lm - lp) / np.where(den < 0, den, 1.0), 0.0)
    f_peak = f[band][k] + shift * (f[1] - f[0])
    strong = sb[rows, k] > 10.0 * np.median(sb, axis=1)
    complete = ok[idx].all(axis=1)
    keep = strong & complete
    t = piece.t0_s + (starts + 0.5 * n) / fs
    return PickupSamples(t[keep], 2.0 * np.pi * f_peak[keep])


def reference_theta(t_grid_s: np.ndarray, omega_rad_s: np.ndarray):
    """Phase function ``theta(t)`` integrated from ``omega`` on a fine grid."""
    theta = np.concatenate([[0.0], cumulative_trapezoid(omega_rad_s, t_grid_s)])

    def theta_of_t(t):
        return np.interp(t, t_grid_s, theta)

    return theta_of_t


def drum_frequency(
    drum: Channel,
    pickup: PickupSamples,
    t_frames_s: np.ndarray,
    lag_s: float = 0.0,
    sigma_s: float = DRUM_SIGMA_S,
) -> DrumFrequency:
    """Read the excitation frequency from the drum at the frame times.

    Parameters
    ----------
    drum : Channel
        Drum accelerometer (m/s^2).
    pickup : PickupSamples
        Speed pickup samples around the frames.
    t_frames_s : ndarray
        Frame times (s), uniform.
    lag_s : float
        Pickup lag used for the reference (s); its error only needs to stay
        within the demodulation bandwidth.
    sigma_s : float
        Gaussian demodulation width (s).
    """
    t_frames_s = np.asarray(t_frames_s, dtype=float)
    pad = 6.0 * sigma_s
    t0, t1 = t_frames_s[0] - pad, t_frames_s[-1] + pad
    grid = np.arange(t0, t1 + 1.0 / drum.rate_hz, 1.0 / drum.rate_hz)
    theta_of_t = reference_theta(grid, pickup.reference(grid, lag_s))
    dem = demodulate(drum, theta_of_t, (t0, t1), (1.0,), sigma_s, t_frames_s, derivative=True)
    dem_noise = demodulate_decimated(drum, theta_of_t, (t0, t1), (NOISE_ORDER,), NOISE_SIGMA_S,
                                     t_frames_s)
    z, dz = dem.z[:, 0], dem.dz_dt[:, 0]
    abs2 = np.abs(z) ** 2
    omega_ref = pickup.reference(t_frames_s, lag_s)
    with np.errstate(invalid="ignore", divide="ignore"):
        omega = omega_ref + np.imag(dz * np.conj(z)) / abs2
    dt = float(np.median(np.diff(t_frames_s))) if t_frames_s.size > 1 else 1.0
    # white noise power in a Gaussian band scales as 1 / sigma
    noise = np.abs(dem_noise.z[:, 0]) ** 2 * (NOISE_SIGMA_S / sigma_s)
    noise = np.where(np.isfinite(noise), noise, np.nanmedian(noise) if np.isfinite(noise).any()
                     else 0.0)
    # noise power averaged over ~0.3 s: one frame's off-order power is itself noisy
    noise = gaussian_filter1d(noise, 0.3 / dt, mode="nearest")
    noise = np.maximum(noise, 1e-12)
    with np.errstate(invalid="ignore", divide="ignore"):
        # white noise through g': E|z_n'|^2 = E|z_n|^2 / (2 sigma^2); the part
        # across z, over |z|^2, is the phase-rate variance
        var = noise / (4.0 * sigma_s**2 * abs2)
        snr = np.sqrt(abs2 / noise)
    bad = ~np.isfinite(omega) | (dem.support < 0.9)
    omega = np.where(bad, np.nan, omega)
    var = np.where(bad, np.inf, var)
    snr = np.where(bad | ~np.isfinite(snr), 0.0, snr)
    return DrumFrequency(t_frames_s, omega, var, 2.0 * np.abs(z), snr, omega_ref)
