"""The excitation tracker: speed pickup and drum signal fused per pass.

1. Per pass, read the drum's phase rate (:mod:`.drum_frequency`).
2. Per file, estimate the pickup lag from the sweeps above resonance, or below it
   when none pass resonance (:mod:`.lag`).
3. Per pass, a Kalman filter and RTS smoother (:mod:`.kalman`) on a uniform
   frame grid fuse the lag-corrected pickup with the drum reading. The drum
   reading's variance is its noise (from its signal-to-noise ratio) plus a
   multiple of its slowly varying disagreement with the lag-corrected pickup:
   across the drum-soil resonance the drum's response phase turns and biases
   its phase rate by ``dphi/domega * domega/dt``; there the pickup carries the
   estimate, elsewhere the far more precise drum reading does.
4. Vibration off is a state: where the smoothed speed is below
   ``omega_on_rad_s``, or in a stretch of shaft speed where the drum never
   shows the excitation tone, ``vibrating`` is False and ``omega`` is 0.

With the eccentric's phase pulse (contract v2) in a pass, each pulse is a
measurement of the shaft angle itself (:mod:`.pulse_phase`): the filter steps
finely throughout, ``theta`` becomes the force's absolute angle
(``phase_absolute``) and its timing scatter gives ``phase_std_rad``; the
pickup and the drum still inform the speed between the pulses.

Without a pickup (or pickup samples in a pass) the drum's strongest spectral
line is the demodulation reference and the drum reading the only measurement;
its resonance bias is then not weighted down. Without a drum channel the
smoothed pickup alone is the estimate. In both cases the lag is not estimated
(``pickup_lag_std_s`` is NaN).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import (
    binary_closing,
    binary_opening,
    gaussian_filter1d,
    label,
    maximum_filter1d,
)

from ..recording import PassWindow, Recording
from ..results.tracking import Excitation
from .drum_frequency import DrumFrequency, PickupSamples, drum_frequency, drum_reference
from .kalman import Q_JERK, PhaseMeasurements, filter_steps, smooth_speed
from .lag import estimate_lag, pickup_noise_var
from .pulse_phase import PulsePhase, pulse_phase

#: Frame rate of the tracker (Hz).
FRAME_RATE_HZ = 100.0
#: Below this speed the vibrator counts as off (rad/s; 5 Hz).
OMEGA_ON_RAD_S = 2.0 * np.pi * 5.0
#: Drum readings below this signal-to-noise ratio are not used.
MIN_DRUM_SNR = 5.0
#: Weight of the drum-pickup disagreement in the drum reading's variance.
BIAS_GAIN = 4.0
#: Smoothing of that disagreement (s): averages the pickup noise, keeps the
#: resonance crossing's systematic bias.
BIAS_SIGMA_S = 0.15
#: Lag uncertainty assumed when the file gives none (s).
FALLBACK_LAG_STD_S = 0.02
#: Model error of the lag estimate (s), added in quadrature to its statistical
#: 1-sigma: the one-mode resonance tail leaves 0-4 ms on the simulated logs.
LAG_MODEL_STD_S = 0.002
#: The filter steps every 0.1 s, not 40 ms, where the speed changes by less
#: than this (rad/s^2; smoothed over ``SLOW_SMOOTH_S``: the pickup's rpm
#: rounding alone reads ~2 rad/s^2 raw) and no faster change is within
#: ``SLOW_MARGIN_S``. Sweeps through resonance run at 50-150 rad/s^2.
SLOW_RATE_RAD_S2 = 3.0
SLOW_SMOOTH_S = 0.25
SLOW_MARGIN_S = 0.5
#: Floor of the drum reading's standard deviation (rad/s): beyond its noise it
#: carries the demodulation's sweep-curvature error, ~0.01-0.03 rad/s.
DRUM_STD_FLOOR_RAD_S = 0.02


def _frames(window: PassWindow, rate_hz: float) -> np.ndarray:
    n = int(np.floor(window.duration_s * rate_hz)) + 1
    return window.t_start_s + np.arange(n) / rate_hz


def _nan_smooth(x: np.ndarray, sigma_frames: float) -> np.ndarray:
    ok = np.isfinite(x)
    num = gaussian_filter1d(np.where(ok, x, 0.0), sigma_frames, mode="nearest")
    den = gaussian_filter1d(ok.astype(float), sigma_frames, mode="nearest")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0.2, num / den, np.nan)


def _slow(ref: np.ndarray, dt_s: float) -> np.ndarray:
    """Frames where the reference speed changes slowly (``SLOW_RATE_RAD_S2``),
    ``SLOW_MARGIN_S`` clear of any faster change: the filter may step coarsely."""
    if ref.size < 3:
        return np.zeros(ref.size, bool)
    rate = np.gradient(gaussian_filter1d(ref, SLOW_SMOOTH_S / dt_s, mode="nearest"), dt_s)
    fast = np.abs(rate) > SLOW_RATE_RAD_S2
    k = 2 * int(round(SLOW_MARGIN_S / dt_s)) + 1
    return ~(maximum_filter1d(fast.astype(np.uint8), k, mode="nearest") > 0)


@dataclass(frozen=True)
class PassReadings:
    """What the tracker reads from one pass before the file-wide lag: the
    frame grid (s), the pickup's samples and the drum's phase rate (None
    without a drum channel or a reference)."""

    t_s: np.ndarray
    pickup: PickupSamples
    drum: DrumFrequency | None
    drum_only: bool


@dataclass(frozen=True)
class FileLag:
    """The pickup lag and noise shared by a file's passes (:func:`file_lag`)."""

    lag_s: float
    lag_std_s: float
    lag_std_used_s: float
    pickup_var: float


def pass_readings(recording: Recording, window: PassWindow,
                  frame_rate_hz: float = FRAME_RATE_HZ) -> PassReadings:
    """Step 1 for one pass: its frames, pickup samples and drum phase rate."""
    drum = recording.channels.get("drum_accel")
    t = _frames(window, frame_rate_hz)
    pk = PickupSamples.from_speed(recording.speed, window.t_start_s - 1.0, window.t_end_s + 1.0)
    ref = pk
    if pk.t_s.size < 3 and drum is not None:
        # no pickup: the drum's own spectral line is the reference, and the
        # drum reading the only measurement (resonance bias not weighted down)
        ref = drum_reference(drum, window.t_start_s - 1.0, window.t_end_s + 1.0)
        pk = PickupSamples(np.zeros(0), np.zeros(0))
    dr = drum_frequency(drum, ref, t) if drum is not None and ref.t_s.size else None
    return PassReadings(t, pk, dr, ref is not pk)


def file_lag(readings: list[PassReadings]) -> FileLag:
    """Step 2: the pickup lag from every pass with both readings, and the
    pickup's noise."""
    with_drum = [r for r in readings if r.drum is not None and not r.drum_only]
    lag, lag_std, _zeta = estimate_lag([r.drum for r in with_drum],
                                       [r.pickup for r in with_drum])
    var_p = pickup_noise_var([r.pickup for r in readings if r.pickup.t_s.size])
    if np.isfinite(lag_std):
        lag_std = float(np.hypot(lag_std, LAG_MODEL_STD_S))
    used = lag_std if np.isfinite(lag_std) else FALLBACK_LAG_STD_S
    return FileLag(float(lag), float(lag_std), float(used), float(var_p))


def track_pass(recording: Recording, window: PassWindow, readings: PassReadings,
               shared: FileLag, frame_rate_hz: float = FRAME_RATE_HZ,
               omega_on_rad_s: float = OMEGA_ON_RAD_S, q_jerk: float = Q_JERK) -> Excitation:
    """Steps 3-4 for one pass: the filter and smoother on its readings."""
    pk, lag = readings.pickup, shared.lag_s
    pp = _pulses(recording, readings.t_s, pk, lag)
    return _track_one(window, readings.t_s, 1.0 / frame_rate_hz, pk, readings.drum, lag,
                      shared.lag_std_s, shared.lag_std_used_s, shared.pickup_var,
                      omega_on_rad_s, q_jerk, pp)


def track_excitation(
    recording: Recording,
    windows: list[PassWindow],
    frame_rate_hz: float = FRAME_RATE_HZ,
    omega_on_rad_s: float = OMEGA_ON_RAD_S,
    q_jerk: float = Q_JERK,
) -> list[Excitation]:
    """Track the excitation speed and phase over each pass.

    The composition of :func:`pass_readings` (per pass), :func:`file_lag`
    (per file) and :func:`track_pass` (per pass), which a caller may also run
    apart (the passes in parallel).

    Parameters
    ----------
    recording : Recording
        Needs the speed pickup or the drum accelerometer (ideally both).
    windows : list of PassWindow
        Passes; one :class:`Excitation` is returned per window, covering it.
    frame_rate_hz : float
        Frame rate of the filter (Hz).
    omega_on_rad_s : float
        Vibration counts as on above this speed (rad/s).
    q_jerk : float
        White-jerk spectral density of the speed model ((rad/s^3)^2/Hz).

    Returns
    -------
    list of Excitation
        The pickup lag is estimated once from all windows and stored in each;
        ``omega_std_rad_s`` is meaningful only where ``vibrating``.
    """
    readings = [pass_readings(recording, w, frame_rate_hz) for w in windows]
    shared = file_lag(readings)
    return [track_pass(recording, w, r, shared, frame_rate_hz, omega_on_rad_s, q_jerk)
            for w, r in zip(windows, readings, strict=True)]


def _pulses(recording: Recording, t: np.ndarray, pk: PickupSamples,
            lag: float) -> PulsePhase | None:
    """The pass's phase pulses as shaft angles (None without enough of them)."""
    m = recording.machine
    if recording.phase_pulse_t_s is None or m is None:
        return None
    drum = recording.channels.get("drum_accel")
    # a CSV column places each pulse on a sample: it is rounded to one sample
    period = 1.0 / drum.rate_hz if recording.format == "csv" and drum is not None else 0.0
    omega_at = (lambda tt: pk.reference(tt, lag)) if pk.t_s.size else None
    return pulse_phase(recording.phase_pulse_t_s, float(t[0]), float(t[-1]),
                       m.phase_pulse_delay_s, m.phase_ref_rad, omega_at, period)


def _phase_measurements(pp: PulsePhase, t: np.ndarray, dt: float
                        ) -> tuple[PhaseMeasurements, float]:
    """The filter's phase measurements, and the phase's 1-sigma from the pulse
    timing at the pass's median pulse speed (rad)."""
    frame = np.clip(np.rint((pp.t_s - t[0]) / dt).astype(np.int64), 0, t.size - 1)
    omega = np.gradient(pp.theta_rad, pp.t_s)  # rad/s at each pulse, from the spacing
    var = (omega * pp.timing_std_s) ** 2
    meas = PhaseMeasurements(frame, t[frame] - pp.t_s, pp.theta_rad, var,
                             float(pp.theta_rad[0]))
    return meas, float(np.median(omega) * pp.timing_std_s)


def _track_one(window, t, dt, pk: PickupSamples, dr: DrumFrequency | None, lag, lag_std,
               lag_std_used, var_p, omega_on, q_jerk, pp: PulsePhase | None = None
               ) -> Excitation:
    n = t.size
    # pickup sample k reads omega at t_k - lag: attach it to the nearest frame
    tc = pk.t_s - lag
    m = np.rint((tc - t[0]) / dt).astype(np.int64)
    ok = (m >= 0) & (m < n)
    m, tc, wp = m[ok], tc[ok], pk.omega_rad_s[ok]
    delta = t[m] - tc
    ref = pk.reference(t, lag) if pk.t_s.size else (
        dr.omega_ref_rad_s if dr is not None else np.zeros(n))
    rate = np.gradient(ref, dt) if n > 1 else np.zeros(n)
    var_pick = var_p + (lag_std_used * rate[m]) ** 2
    drum_w = drum_v = None
    if dr is not None:
        use = dr.snr > MIN_DRUM_SNR
        bias = _nan_smooth(np.where(use, dr.omega_rad_s - ref, np.nan), BIAS_SIGMA_S / dt)
        drum_w = np.where(use, dr.omega_rad_s, np.nan)
        drum_v = np.where(use, dr.var_rad2_s2 + DRUM_STD_FLOOR_RAD_S**2
                          + BIAS_GAIN * np.nan_to_num(bias) ** 2, np.inf)
    have_drum = drum_w is not None and np.isfinite(drum_w).any()
    omega0 = float(wp[0]) if wp.size else (
        float(drum_w[np.isfinite(drum_w)][0]) if have_drum else 0.0)
    if wp.size == 0 and not have_drum and pp is None:
        zeros = np.zeros(n)
        return Excitation(t, zeros, np.full(n, np.nan), zeros.copy(), zeros.copy(),
                          np.zeros(n, bool), float(lag), float(lag_std))
    phase, phase_std = (None, float("nan")) if pp is None else _phase_measurements(pp, t, dt)
    # with pulses the filter steps finely throughout: each pulse sits within
    # 20 ms of its step, where the phase's second-order expansion leaves
    # jerk * delta^3 / 6, 2e-4 rad on a 150 rad/s^3 run-up
    steps = filter_steps(n, None if pp is not None else _slow(ref, dt))
    x, P = smooth_speed(n, dt, m, delta, wp, var_pick, drum_w, drum_v, omega0, q_jerk,
                        steps=steps, phase=phase)
    omega, domega, theta = x[:, 1].copy(), x[:, 2].copy(), x[:, 0].copy()
    std = np.sqrt(np.maximum(P[:, 1, 1], 0.0))
    on = omega > omega_on
    k = max(1, int(round(0.2 / dt)))
    on = binary_opening(binary_closing(on, np.ones(k)), np.ones(k))
    if dr is not None:
        # a stretch of shaft speed without any excitation tone on the drum is off
        tone = gaussian_filter1d(dr.snr, 0.1 / dt, mode="nearest")
        seg, n_seg = label(on)
        for i in range(1, n_seg + 1):
            sel = seg == i
            if not np.any(tone[sel] > 3.0):
                on[sel] = False
        if pk.t_s.size == 0:  # drum only: nothing else says the vibrator runs
            on &= binary_closing(tone > 3.0, np.ones(k))
    omega[~on] = 0.0
    domega[~on] = 0.0
    return Excitation(t, omega, std, domega, theta, on, float(lag), float(lag_std),
                      drum_referenced=bool(pk.t_s.size == 0 and have_drum and pp is None),
                      phase_absolute=pp is not None, phase_std_rad=phase_std)
