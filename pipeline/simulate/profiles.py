"""Hydrostatic vibrator speed profiles of a compaction run.

A pass is: idle (vibration off, ``omega = 0``), run-up from rest to the
operating speed, steady operation with a small band-limited speed wander,
run-down to rest, idle. A compaction run is several passes in a row, each on
soil of its own stiffness ``k1`` and damping ratio ``zeta``.

Run-up and run-down follow a raised cosine, ``omega = omega_op (1 - cos(pi s))/2``
with ``s`` the fraction of the ramp done: ``omega`` and ``domega/dt`` are both
continuous (C1), as a hydrostatic drive with a pressure-limited pump gives.
The wander multiplies the whole profile, ``omega = base (1 + w(t))``, with
``w`` a sum of slow sines of random phase whose amplitudes add up to the
wander fraction, so ``|w| <= wander_frac`` everywhere.

Soil damping: ``c1 = 2 zeta sqrt(k1 m1)``, ``zeta`` the damping ratio of the
drum mass ``m1`` alone on the soil's Kelvin-Voigt element ``(k1, c1)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_simpson

#: Slow sines making up the speed wander, and their frequency band (Hz).
WANDER_TERMS = 6
WANDER_BAND_HZ = (0.05, 0.6)


def soil_damping_ns_per_m(k1_n_per_m: float, zeta: float, m1_kg: float) -> float:
    """``c1 = 2 zeta sqrt(k1 m1)`` (N s/m) of the drum-on-soil oscillator."""
    if k1_n_per_m <= 0 or m1_kg <= 0 or zeta < 0:
        raise ValueError(f"need k1 > 0, m1 > 0, zeta >= 0; got {k1_n_per_m}, {m1_kg}, {zeta}")
    return 2.0 * zeta * float(np.sqrt(k1_n_per_m * m1_kg))


@dataclass(frozen=True)
class PassSpec:
    """One pass of the roller over the soil.

    Parameters
    ----------
    k1_n_per_m : float
        Soil stiffness under the drum (N/m).
    zeta : float
        Soil damping ratio (see :func:`soil_damping_ns_per_m`).
    omega_op_rad_s : float
        Operating vibrator speed (rad/s).
    idle_before_s : float
        Vibration off before the run-up (s).
    run_up_s, steady_s, run_down_s : float
        Durations of the speed profile's parts (s).
    wander_frac : float
        Peak relative speed wander in steady operation (0.003 is +-0.3 %).
    k1_factor : callable, optional
        The soil along the pass: ``k1(t) = k1_n_per_m * k1_factor(t)`` with
        ``t`` in seconds from the pass's run-up start (an array in, an array
        out); None for homogeneous soil.
    travel_speed_m_s : float
        The roller's travel speed over the pass (m/s), for distances along it.
    marked_span : {"vibration", "steady"}
        Where the log's pass markers lie: around the run-up, steady part and
        run-down (``vibration``), or inside the steady part (``steady``: the
        vibrator was started before the lane and stopped after it, so the pass
        as logged has neither run-up nor run-down).
    """

    k1_n_per_m: float
    zeta: float
    omega_op_rad_s: float
    idle_before_s: float = 2.0
    run_up_s: float = 3.0
    steady_s: float = 12.0
    run_down_s: float = 3.0
    wander_frac: float = 0.003
    k1_factor: Callable[[np.ndarray], np.ndarray] | None = None
    travel_speed_m_s: float = 1.1
    marked_span: str = "vibration"

    def __post_init__(self) -> None:
        if self.marked_span not in ("vibration", "steady"):
            raise ValueError(f"PassSpec.marked_span = {self.marked_span!r}: expected "
                             "'vibration' or 'steady'")
        for name in ("k1_n_per_m", "omega_op_rad_s", "run_up_s", "run_down_s", "steady_s",
                     "travel_speed_m_s"):
            if not getattr(self, name) > 0:
                raise ValueError(f"PassSpec.{name} = {getattr(self, name)!r}: must be > 0")
        for name in ("zeta", "idle_before_s", "wander_frac"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"PassSpec.{name} = {getattr(self, name)!r}: must be >= 0")


@dataclass(frozen=True)
class PassTiming:
    """Where one pass lies on the run's time axis (s from the first sample)."""

    run_up_start_s: float
    steady_start_s: float
    run_down_start_s: float
    run_down_end_s: float
    omega_op_rad_s: float
    wander_frac: float
    wander_amp: np.ndarray  # (WANDER_TERMS,) relative amplitudes, sum = wander_frac
    wander_freq_hz: np.ndarray
    wander_phase_rad: np.ndarray


@dataclass(frozen=True)
class RunProfile:
    """The speed profile of a whole run: passes in time order, then idle."""

    passes: tuple[PassTiming, ...]
    duration_s: float


def build_profile(
    passes: list[PassSpec], tail_idle_s: float, rng: np.random.Generator
) -> RunProfile:
    """Lay the passes end to end and draw each pass's speed wander.

    Parameters
    ----------
    passes : list of PassSpec
    tail_idle_s : float
        Idle after the last pass (s).
    rng : numpy.random.Generator
        Source of the wander phases and frequencies.
    """
    if not passes:
        raise ValueError("a run needs at least one pass")
    t = 0.0
    out = []
    for p in passes:
        t0 = t + p.idle_before_s
        t1 = t0 + p.run_up_s
        t2 = t1 + p.steady_s
        t3 = t2 + p.run_down_s
        weights = rng.uniform(0.5, 1.0, WANDER_TERMS)
        freqs = rng.uniform(*WANDER_BAND_HZ, WANDER_TERMS)
        phases = rng.uniform(0.0, 2.0 * np.pi, WANDER_TERMS)
        amp = p.wander_frac * weights / weights.sum()
        out.append(PassTiming(t0, t1, t2, t3, p.omega_op_rad_s, p.wander_frac,
                              amp, freqs, phases))
        t = t3
    return RunProfile(tuple(out), t + float(tail_idle_s))


def _pass_base(p: PassTiming, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Raised-cosine base speed of one pass and its time derivative."""
    w_op = p.omega_op_rad_s
    base = np.zeros_like(t)
    dbase = np.zeros_like(t)
    up = (t >= p.run_up_start_s) & (t < p.steady_start_s)
    T_up = p.steady_start_s - p.run_up_start_s
    s = (t[up] - p.run_up_start_s) / T_up
    base[up] = 0.5 * w_op * (1.0 - np.cos(np.pi * s))
    dbase[up] = 0.5 * w_op * np.pi / T_up * np.sin(np.pi * s)
    st = (t >= p.steady_start_s) & (t < p.run_down_start_s)
    base[st] = w_op
    dn = (t >= p.run_down_start_s) & (t < p.run_down_end_s)
    T_dn = p.run_down_end_s - p.run_down_start_s
    s = (t[dn] - p.run_down_start_s) / T_dn
    base[dn] = 0.5 * w_op * (1.0 + np.cos(np.pi * s))
    dbase[dn] = -0.5 * w_op * np.pi / T_dn * np.sin(np.pi * s)
    return base, dbase


def _pass_wander(p: PassTiming, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Relative wander ``w(t)`` and ``dw/dt``."""
    arg = 2.0 * np.pi * p.wander_freq_hz[:, None] * t[None, :] + p.wander_phase_rad[:, None]
    w = p.wander_amp @ np.sin(arg)
    dw = (p.wander_amp * 2.0 * np.pi * p.wander_freq_hz) @ np.cos(arg)
    return w, dw


def speed(profile: RunProfile, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vibrator speed ``omega`` (rad/s) and ``domega/dt`` (rad/s^2) at ``t_s``.

    Any times may be asked for (the speed pickup reads ``omega(t - lag)``).
    """
    t = np.asarray(t_s, dtype=float)
    omega = np.zeros_like(t)
    domega = np.zeros_like(t)
    for p in profile.passes:
        on = (t >= p.run_up_start_s) & (t < p.run_down_end_s)
        if not on.any():
            continue
        tt = t[on]
        base, dbase = _pass_base(p, tt)
        if p.wander_frac > 0:
            w, dw = _pass_wander(p, tt)
        else:
            w, dw = np.zeros_like(tt), np.zeros_like(tt)
        omega[on] = base * (1.0 + w)
        domega[on] = dbase * (1.0 + w) + base * dw
    return omega, domega


def theta_on_grid(omega_rad_s: np.ndarray, dt_s: float) -> np.ndarray:
    """Shaft angle ``theta = integral of omega`` (rad) on a uniform grid, theta[0] = 0.

    Cumulative Simpson: fourth order, so over a run sampled at 1 kHz or more
    the phase error is far below the float rounding of ``theta`` itself.
    """
    if omega_rad_s.size < 2:
        return np.zeros_like(omega_rad_s)
    theta = np.empty_like(omega_rad_s)
    theta[0] = 0.0
    theta[1:] = cumulative_simpson(omega_rad_s, dx=dt_s)
    return theta


def eccentric_force_n(m0r_kgm: float, omega_rad_s: np.ndarray, domega_rad_s2: np.ndarray,
                      theta_rad: np.ndarray) -> np.ndarray:
    """Vertical eccentric force on the drum, ``m0r (omega^2 sin theta - domega/dt cos theta)`` (N)."""
    return m0r_kgm * (omega_rad_s**2 * np.sin(theta_rad) - domega_rad_s2 * np.cos(theta_rad))
