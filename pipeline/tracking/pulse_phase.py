"""The eccentric's phase from its once-per-revolution pulse.

Contract v2: the pulse fires when the shaft angle ``theta`` passes
``phase_ref_rad`` (mod 2 pi), logged ``phase_pulse_delay_s`` late. So pulse
``k`` at logged time ``t_k`` gives

    theta(t_k - phase_pulse_delay_s) = phase_ref_rad + 2 pi n_k,

with ``n_k`` the revolutions counted from the pass's first pulse. Between two
pulses the count advances by the revolutions the speed says the shaft made
(one, unless pulses were missed), so a gap costs no phase.

Timing scatter: the third difference of successive pulse times removes a
phase that is cubic over four revolutions (a steady speed, a run-up's
constant acceleration) and leaves ``20 sigma_t^2`` of independent timing
errors; its robust spread gives ``sigma_t``. A CSV's pulse sits on a sample:
its rounding, uniform over one sample, is at least ``1 / (rate sqrt 12)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Fewer pulses than this in a pass: it is tracked from the speed alone.
MIN_PULSES = 8
#: Normal-consistent scale of the median absolute deviation.
MAD_TO_STD = 1.4826
#: Floor of the pulse timing scatter (s): the simulator's and loggers' clocks
#: are good to well under a microsecond; below this the filter gains nothing.
MIN_TIMING_STD_S = 1e-7


@dataclass(frozen=True)
class PulsePhase:
    """The shaft angle at the pulse instants of one pass.

    Attributes
    ----------
    t_s : ndarray (m,)
        True instants of the pulses (the declared delay taken off), seconds
        from the recording's time zero.
    theta_rad : ndarray (m,)
        ``phase_ref_rad + 2 pi n_k`` at those instants.
    timing_std_s : float
        1-sigma of one pulse's timing (s), from the pulses' own scatter and,
        for a sampled pulse, its rounding to the sample.
    missed : int
        Revolutions without a pulse inside the pass (counted from the speed).
    """

    t_s: np.ndarray
    theta_rad: np.ndarray
    timing_std_s: float
    missed: int


def timing_scatter_s(t_s: np.ndarray) -> float:
    """Robust 1-sigma of independent timing errors of the pulses (s).

    Uses third differences within runs of regular spacing (a run-up's first
    revolutions and the stop between passes are left out by their spacing).
    """
    d = np.diff(t_s)
    if d.size < 4:
        return float("nan")
    ratio = d[1:] / d[:-1]
    # spacings within 30 % of their neighbours': no gap, no stop in between
    regular = (ratio > 0.77) & (ratio < 1.3)
    ok = regular[:-1] & regular[1:]
    d3 = np.diff(t_s, 3)[ok[: t_s.size - 3]]
    if d3.size < 3:
        return float("nan")
    mad = np.median(np.abs(d3 - np.median(d3)))
    return float(MAD_TO_STD * mad / np.sqrt(20.0))


def revolutions_between(t_s: np.ndarray, omega_at: Callable[[np.ndarray], np.ndarray] | None
                        ) -> np.ndarray:
    """Whole revolutions between successive pulses (>= 1), shape (m - 1,).

    From the speed where it is known (``omega_at``, rad/s: the mean speed over
    each interval times its length, over 2 pi), else from each spacing against
    the median of its neighbours'.
    """
    d = np.diff(t_s)
    if d.size == 0:
        return np.zeros(0, np.int64)
    if omega_at is not None:
        # three-point Simpson rule of omega over each interval
        mid = 0.5 * (t_s[1:] + t_s[:-1])
        w = (omega_at(t_s[:-1]) + 4.0 * omega_at(mid) + omega_at(t_s[1:])) / 6.0
        n = np.rint(w * d / (2.0 * np.pi))
    else:
        pad = np.pad(d, 3, mode="edge")
        local = np.median(np.lib.stride_tricks.sliding_window_view(pad, 7), axis=1)
        n = np.rint(d / local)
    return np.maximum(n, 1).astype(np.int64)


def pulse_phase(pulse_t_s: np.ndarray | None, t0_s: float, t1_s: float, delay_s: float,
                phase_ref_rad: float, omega_at: Callable[[np.ndarray], np.ndarray] | None,
                sample_period_s: float = 0.0) -> PulsePhase | None:
    """The pulses of one pass as shaft-angle measurements, or None if too few.

    Parameters
    ----------
    pulse_t_s : ndarray or None
        The recording's pulse instants as logged (s), increasing.
    t0_s, t1_s : float
        The pass's frame span (s).
    delay_s : float
        The machine's ``phase_pulse_delay_s`` (s), taken off each pulse.
    phase_ref_rad : float
        The machine's ``phase_ref_rad`` (rad).
    omega_at : callable or None
        The shaft speed from the pickup (rad/s) at given times, for counting
        revolutions across missed pulses; None: from the spacing alone.
    sample_period_s : float
        The pulse's quantization step (s): one sample for a CSV column, 0 for
        time-stamped pulses.
    """
    if pulse_t_s is None:
        return None
    t = np.asarray(pulse_t_s, dtype=float) - float(delay_s)
    t = t[(t >= t0_s) & (t <= t1_s)]
    if t.size < MIN_PULSES:
        return None
    n = revolutions_between(t, omega_at)
    theta = phase_ref_rad + 2.0 * np.pi * np.concatenate(([0], np.cumsum(n)))
    # a long stop between two stretches of pulses is no missed pulse
    missed = int(np.sum((n - 1)[(n > 1) & (np.diff(t) < 1.0)]))
    scatter = timing_scatter_s(t)
    quant = sample_period_s / np.sqrt(12.0)
    std = max(np.nan_to_num(scatter, nan=quant), quant, MIN_TIMING_STD_S)
    return PulsePhase(t, theta, float(std), missed)
