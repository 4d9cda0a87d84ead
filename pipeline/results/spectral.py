"""Results of the spectral stage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ResponseCurve:
    """A measured response curve: amplitudes against excitation frequency.

    Displacement amplitudes (magnitudes) at order 1. ``direction`` is
    ``run_up`` or ``run_down``. Arrays share one length, sorted by time.
    """

    direction: str
    t_s: np.ndarray
    omega_rad_s: np.ndarray
    omega_std_rad_s: np.ndarray
    a1_m: np.ndarray
    ax_m: np.ndarray | None
    aphi_rad: np.ndarray | None


@dataclass(frozen=True)
class ResonancePeak:
    """A resonance candidate on a response curve (a first guess only).

    ``amplitude_m`` is in the curve quantity's unit (m, or rad for pitch);
    ``prominence`` is the peak's prominence over the curve's local noise
    (dimensionless); ``half_power_width_rad_s`` is None where the curve does not
    fall to ``1/sqrt(2)`` of the peak on both sides. See
    :func:`pipeline.spectral.find_peaks` for its biases.
    """

    direction: str
    omega_rad_s: float
    amplitude_m: float
    half_power_width_rad_s: float | None
    prominence: float


@dataclass(frozen=True)
class Spectrogram:
    """Power spectral density over time of one accelerometer."""

    channel: str
    t_s: np.ndarray  # (n_t,) frame centres
    f_hz: np.ndarray  # (n_f,)
    psd_db: np.ndarray  # (n_t, n_f), dB re 1 (m/s^2)^2/Hz, float32


@dataclass(frozen=True)
class Indicators:
    """Compaction-meter indicators over time and their steady-state medians.

    ``cmv`` = 300 A2/A1 (Geodynamik), ``rmv`` = 300 A0.5/A1, ``ccv`` Sakai,
    ``liftoff`` True where contact is judged lost (definitions and sources in
    :mod:`pipeline.spectral.indicators`). ``liftoff_fraction`` is over the
    steady frames; ``liftoff_first_s`` the first lift-off frame of the pass.
    """

    t_s: np.ndarray
    cmv: np.ndarray
    rmv: np.ndarray
    ccv: np.ndarray
    liftoff: np.ndarray
    cmv_steady: float
    rmv_steady: float
    ccv_steady: float
    liftoff_fraction: float
    liftoff_first_s: float | None
