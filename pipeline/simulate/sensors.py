"""Sensor models: the three accelerometers and the vibrator speed pickup.

The dynamics give the exact point accelerations at the output instants; the
sensors add what real ones add: a bias, white noise, the diesel engine's firing
tone on the two frame sensors, quantization over the range and clipping at it.
The speed pickup reads the shaft speed late by a fixed lag, with noise, in
whole rpm. Dropped blocks and NaN samples can be placed by time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..recording import ACCEL_CHANNELS, FLAG_CLIPPED, FLAG_DROPPED, FLAG_NAN, Channel

RAD_S_PER_RPM = 2.0 * np.pi / 60.0


@dataclass(frozen=True)
class SensorSpec:
    """Sensor settings of a simulated log.

    Per-channel tuples are ordered drum, front, rear.

    Parameters
    ----------
    accel_rate_hz : float
        Accelerometer sample rate (Hz), >= 200.
    accel_range_mps2 : float
        Full-scale range; readings clip at +-range (m/s^2).
    accel_bits : int
        ADC resolution over the range ``[-range, +range)``.
    accel_noise_mps2, accel_bias_mps2 : tuple of 3 floats
        White-noise RMS and constant bias (m/s^2).
    engine_rpm, engine_order : float, int
        Diesel speed and firing order (2 for a four-stroke four-cylinder):
        the tone is at ``engine_order * engine_rpm / 60`` Hz.
    engine_tone_mps2 : tuple of 3 floats
        Tone amplitude per sensor (m/s^2); the drum is isolated from the engine.
    engine_wander_frac : float
        Peak relative wander of the engine speed.
    speed_rate_hz : float
        Speed pickup sample rate (Hz), 10 to 100.
    speed_noise_rpm : float
        Pickup noise RMS before the rounding to whole rpm.
    speed_lag_s : float
        Pickup latency: the sample at ``t`` reads ``omega(t - lag)`` (s).
    block_samples : int
        Samples per logged block; dropped samples come in whole blocks.
    dropped_blocks : tuple of (channel, t_s)
        Drop the block holding time ``t_s`` (s from the first sample) of ``channel``.
    nan_samples : tuple of (channel, t_s)
        Make the sample at ``t_s`` of ``channel`` NaN.
    phase_pulse : bool
        Log the eccentric's phase pulse (contract v2 ``/vibrator/phase``): one
        pulse per revolution where ``theta = phase_ref_rad (mod 2 pi)``, late by
        the machine's ``phase_pulse_delay_s``.
    phase_pulse_jitter_s : float
        RMS of the pulse's timing scatter (s): about 1e-5 for a logger that
        timestamps the edge; the CSV writer's one-sample rounding comes on top.
    """

    accel_rate_hz: float = 1000.0
    accel_range_mps2: float = 500.0
    accel_bits: int = 16
    accel_noise_mps2: tuple[float, float, float] = (0.05, 0.02, 0.02)
    accel_bias_mps2: tuple[float, float, float] = (0.03, -0.02, 0.015)
    engine_rpm: float = 2200.0
    engine_order: int = 2
    engine_tone_mps2: tuple[float, float, float] = (0.0, 0.4, 0.25)
    engine_wander_frac: float = 0.005
    speed_rate_hz: float = 50.0
    speed_noise_rpm: float = 1.0
    speed_lag_s: float = 0.03
    block_samples: int = 100
    dropped_blocks: tuple[tuple[str, float], ...] = ()
    nan_samples: tuple[tuple[str, float], ...] = ()
    phase_pulse: bool = False
    phase_pulse_jitter_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.phase_pulse_jitter_s >= 0:
            raise ValueError(f"phase_pulse_jitter_s = {self.phase_pulse_jitter_s}: must be >= 0")
        if self.accel_rate_hz < 200:
            raise ValueError(f"accel_rate_hz = {self.accel_rate_hz}: the contract needs >= 200")
        if not 10 <= self.speed_rate_hz <= 100:
            raise ValueError(f"speed_rate_hz = {self.speed_rate_hz}: must be 10 to 100")
        for ch, _ in self.dropped_blocks + self.nan_samples:
            if ch not in ACCEL_CHANNELS:
                raise ValueError(f"unknown channel {ch!r}; expected one of {ACCEL_CHANNELS}")

    @property
    def lsb_mps2(self) -> float:
        """Quantization step (m/s^2)."""
        return 2.0 * self.accel_range_mps2 / 2**self.accel_bits

    def as_dict(self) -> dict:
        """The settings as plain JSON values, for the truth sidecar."""
        return {
            "accel_rate_hz": self.accel_rate_hz,
            "accel_range_mps2": self.accel_range_mps2,
            "accel_bits": self.accel_bits,
            "accel_lsb_mps2": self.lsb_mps2,
            "accel_noise_mps2": dict(zip(ACCEL_CHANNELS, self.accel_noise_mps2, strict=True)),
            "accel_bias_mps2": dict(zip(ACCEL_CHANNELS, self.accel_bias_mps2, strict=True)),
            "engine_tone_hz": self.engine_order * self.engine_rpm / 60.0,
            "engine_tone_mps2": dict(zip(ACCEL_CHANNELS, self.engine_tone_mps2, strict=True)),
            "speed_rate_hz": self.speed_rate_hz,
            "speed_noise_rpm": self.speed_noise_rpm,
            "speed_quantization_rpm": 1.0,
            "speed_lag_s": self.speed_lag_s,
            "block_samples": self.block_samples,
            "dropped_blocks": [[c, t] for c, t in self.dropped_blocks],
            "nan_samples": [[c, t] for c, t in self.nan_samples],
            **({"phase_pulse": True, "phase_pulse_jitter_s": self.phase_pulse_jitter_s}
               if self.phase_pulse else {}),
        }


def engine_tone(spec: SensorSpec, t_s: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Unit-amplitude engine firing tone with a slow speed wander, shape (n,)."""
    f0 = spec.engine_order * spec.engine_rpm / 60.0
    f_w = rng.uniform(0.05, 0.3, 3)
    p_w = rng.uniform(0.0, 2.0 * np.pi, 3)
    phase0 = rng.uniform(0.0, 2.0 * np.pi)
    # phase of f0 (1 + wander), wander = sum of sines, integrated analytically
    amp = spec.engine_wander_frac / 3.0
    phase = 2.0 * np.pi * f0 * t_s + phase0
    for f, p in zip(f_w, p_w, strict=True):
        phase += f0 * amp / f * (np.cos(p) - np.cos(2.0 * np.pi * f * t_s + p))
    return np.sin(phase)


def accel_channels(
    spec: SensorSpec, point_accel_mps2: np.ndarray, rng: np.random.Generator
) -> tuple[dict[str, Channel], dict[str, int]]:
    """The three accelerometer channels from the true point accelerations.

    Parameters
    ----------
    spec : SensorSpec
    point_accel_mps2 : ndarray, shape (n, 3)
        True drum, front and rear accelerations at ``t = i / accel_rate_hz`` (m/s^2).
    rng : numpy.random.Generator

    Returns
    -------
    channels : dict of Channel
        float32 values, uint8 flags (``FLAG_CLIPPED``, ``FLAG_DROPPED``, ``FLAG_NAN``).
    clipped : dict of int
        Samples clipped at the range, per channel.
    """
    n = point_accel_mps2.shape[0]
    t = np.arange(n) / spec.accel_rate_hz
    tone = engine_tone(spec, t, rng)
    lsb, rail = spec.lsb_mps2, spec.accel_range_mps2
    channels: dict[str, Channel] = {}
    clipped: dict[str, int] = {}
    for j, name in enumerate(ACCEL_CHANNELS):
        v = (point_accel_mps2[:, j] + spec.accel_bias_mps2[j]
             + spec.engine_tone_mps2[j] * tone
             + spec.accel_noise_mps2[j] * rng.standard_normal(n))
        v = np.round(v / lsb) * lsb
        lo, hi = -rail, rail - lsb
        flags = np.zeros(n, dtype=np.uint8)
        at_rail = (v <= lo) | (v >= hi)
        flags[at_rail] |= FLAG_CLIPPED
        v = np.clip(v, lo, hi).astype(np.float32)
        clipped[name] = int(at_rail.sum())
        for ch, t_drop in spec.dropped_blocks:
            if ch == name:
                blk = int(t_drop * spec.accel_rate_hz) // spec.block_samples
                sl = slice(blk * spec.block_samples, (blk + 1) * spec.block_samples)
                flags[sl] = FLAG_DROPPED
                v[sl] = np.nan
        for ch, t_nan in spec.nan_samples:
            if ch == name:
                i = int(round(t_nan * spec.accel_rate_hz))
                if 0 <= i < n and not flags[i] & FLAG_DROPPED:
                    v[i] = np.nan
                    flags[i] = FLAG_NAN
        channels[name] = Channel(name, 0.0, float(spec.accel_rate_hz), v, flags,
                                 sensor=f"{name}-sim")
    return channels, clipped


def pickup_samples(
    spec: SensorSpec,
    duration_s: float,
    omega_at,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Speed pickup readings: times (s) and whole rpm, reading ``omega(t - lag)``.

    Noise is added while the shaft turns; a still shaft reads exactly 0 rpm.

    Parameters
    ----------
    spec : SensorSpec
    duration_s : float
        Samples are taken at ``k / speed_rate_hz < duration_s``.
    omega_at : callable
        ``omega_at(t_s) -> omega_rad_s``, the true shaft speed at any times.
    rng : numpy.random.Generator
    """
    n = int(np.ceil(duration_s * spec.speed_rate_hz - 1e-9))
    t = np.arange(n) / spec.speed_rate_hz
    rpm = omega_at(t - spec.speed_lag_s) / RAD_S_PER_RPM
    noisy = rpm + spec.speed_noise_rpm * rng.standard_normal(n)
    # a still shaft gives no pulses: the pickup reads exactly 0
    return t, np.where(rpm > 0.0, np.maximum(np.round(noisy), 0.0), 0.0)


def phase_pulses(theta_rad: np.ndarray, dt_s: float, phase_ref_rad: float) -> np.ndarray:
    """True instants (s) where the shaft angle passes ``phase_ref_rad (mod 2 pi)``.

    Parameters
    ----------
    theta_rad : ndarray
        Shaft angle ``theta`` (rad) on a uniform grid from ``t = 0``,
        non-decreasing (the shaft never turns back).
    dt_s : float
        Grid step (s).
    phase_ref_rad : float
        The reference angle (rad).

    Notes
    -----
    Linear interpolation of ``theta`` between grid points: its error is
    ``domega/dt h^2 / 8``, below 1e-5 rad for a 140 rad/s^2 run-up on the
    simulator's sub-millisecond grid, a few ns of pulse time.
    """
    two_pi = 2.0 * np.pi
    k0 = np.ceil((theta_rad[0] - phase_ref_rad) / two_pi)
    k1 = np.floor((theta_rad[-1] - phase_ref_rad) / two_pi)
    if k1 < k0:
        return np.zeros(0)
    targets = phase_ref_rad + two_pi * np.arange(k0, k1 + 1)
    j = np.clip(np.searchsorted(theta_rad, targets, side="left"), 1, theta_rad.size - 1)
    lo, hi = theta_rad[j - 1], theta_rad[j]
    frac = np.where(hi > lo, (targets - lo) / np.where(hi > lo, hi - lo, 1.0), 1.0)
    return (j - 1 + frac) * dt_s
