"""Order tracking: complex amplitudes at orders of the tracked excitation.

For each accelerometer and order ``k``, ``A_k(t) = 2i LPF(a(t) exp(-i k theta(t)))``
(convention ``a(t) = Im(A exp(i k theta))``), the low-pass a Gaussian applied by
normalized convolution so that invalid samples carry no weight
(:mod:`.demod`). The frames are 10 samples apart at 1 kHz and the kernel is
about a hundred frames wide, so the low-pass runs as a two-stage cascade at the
frame rate (:func:`.demod.demodulate_decimated`), the same Gaussian for a
fraction of the arithmetic of a full-rate convolution.

Bandwidth. Two demands meet:

- reject the neighbouring half-order: orders are 0.5 apart, so at the lowest
  tracked speed ``omega_min`` the neighbour sits ``0.5 omega_min / (2 pi)`` Hz
  away (5 Hz at the default 10 Hz); the kernel is sized for a response of 1e-3
  (-60 dB) there: ``sigma = sqrt(ln(1000) / (2 pi^2)) / f_stop`` = 0.118 s;
- follow the envelope of a resonance crossing lasting about a second: the
  Gaussian's -3 dB frequency is then 1.1 Hz and its full width at half height
  0.28 s, so a crossing of 1 s loses a few percent of its peak at most.

Above ``omega_min`` the rejection only improves (the Gaussian has no side
lobes); the engine's firing tone leaks into an order only while it lies within
about 1 Hz of it.

Nyquist. An order at or above half the channel's sample rate is not in the
samples: demodulating there returns the alias (the tone at ``fs - k f``) or
noise, which looks like a real amplitude. Each order is NaN in every frame
where ``k f + f_stop / 2 >= fs / 2`` (``f_stop`` the half-order rejection
frequency above), i.e. unless the order and its alias lie at least ``f_stop``
apart; the channel's ``valid`` frames need order 1.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model.sensor_response import (
    drum_chain_declared,
    drum_response,
    frame_response,
    lowpass_declared,
)
from ..recording import Channel, PassWindow, Recording
from ..results.tracking import ORDERS, Excitation, OrderAmplitudes
from .demod import (
    OrderMixer,
    demodulate_decimated,
    gaussian_bandwidth_hz,
    gaussian_sigma_for_rejection,
)

#: Lowest speed the bandwidth is designed for (rad/s; 10 Hz).
OMEGA_MIN_RAD_S = 2.0 * np.pi * 10.0
#: A frame is valid when at least this fraction of its kernel weight is valid
#: samples: a gap's edges leak neighbouring orders, ~g(d)/(0.5 omega) of their
#: amplitude at distance d, so little missing weight is tolerated.
MIN_SUPPORT = 0.95

#: Orders between the harmonics and half-orders, where the drum carries only
#: its sensor's noise: the floor the lift-off indicator must not mistake for
#: distortion.
NOISE_ORDERS = (1.25, 1.75, 2.25)
#: The noise orders reject order 1 and 1.5 (a quarter order away) by > 60 dB
#: above this speed with the order kernel (rad/s; 25 Hz).
NOISE_OMEGA_MIN_RAD_S = 2.0 * np.pi * 25.0

_CHANNELS = (("drum_mps2", "drum_accel"), ("front_mps2", "frame_front_accel"),
             ("rear_mps2", "frame_rear_accel"))


def order_sigma_s(omega_min_rad_s: float = OMEGA_MIN_RAD_S) -> float:
    """Gaussian width (s) rejecting the half-order neighbour at ``omega_min`` by 60 dB."""
    return gaussian_sigma_for_rejection(0.5 * omega_min_rad_s / (2.0 * np.pi), 1e-3)


def below_nyquist(orders, omega_rad_s: np.ndarray, rate_hz: float,
                  omega_min_rad_s: float = OMEGA_MIN_RAD_S) -> np.ndarray:
    """Mask (n_frames, n_orders): order ``k`` at ``omega`` is resolved at ``rate_hz``.

    True where ``k f + f_stop / 2 < rate_hz / 2`` with ``f = omega / (2 pi)`` and
    ``f_stop = 0.5 omega_min / (2 pi)``: the order and its alias at
    ``rate_hz - k f`` are at least ``f_stop`` apart, so the low-pass separates them.
    """
    f = np.asarray(omega_rad_s, float)[:, None] / (2.0 * np.pi)
    k = np.asarray(orders, float)[None, :]
    f_stop = 0.5 * omega_min_rad_s / (2.0 * np.pi)
    with np.errstate(invalid="ignore"):
        return (k * f + 0.5 * f_stop) < 0.5 * float(rate_hz)


#: Harmonics of the excitation (orders 1 to this) checked for folding onto
#: the tracked orders: a drum off the soil carries them (its contact force a
#: pulse train), and a logger without an anti-alias filter folds them back.
FOLD_HARMONICS = 8


def folded_onto(orders, omega_rad_s: np.ndarray, rate_hz: float,
                omega_min_rad_s: float = OMEGA_MIN_RAD_S,
                harmonics: int = FOLD_HARMONICS) -> np.ndarray:
    """Mask (n_frames, n_orders): a harmonic of the excitation folds onto order ``k``.

    Harmonic ``h`` (1 to ``harmonics``) at ``h f`` is sampled as
    ``|h f - m rate_hz|`` (``m >= 1``); where that lies within ``f_stop`` (the
    order low-pass's stop band, ``0.5 omega_min / (2 pi)``) of ``k f``, order
    ``k`` reads the harmonic as its own. Example: at 200 Hz, a 40 Hz
    excitation's harmonic 3 (120 Hz) folds to 80 Hz, onto order 2.
    """
    f = np.asarray(omega_rad_s, float)[:, None, None] / (2.0 * np.pi)
    k = np.asarray(orders, float)[None, :, None]
    h = np.arange(1, harmonics + 1, dtype=float)[None, None, :]
    f_stop = 0.5 * omega_min_rad_s / (2.0 * np.pi)
    fs = float(rate_hz)
    f_top = float(np.nanmax(f, initial=0.0))
    hit = np.zeros((f.shape[0], k.shape[1]), bool)
    with np.errstate(invalid="ignore"):
        for m in range(1, int(np.ceil((harmonics * f_top + f_stop) / fs)) + 1):
            near = np.abs(np.abs(h * f - m * fs) - k * f) < f_stop
            hit |= near.any(axis=2)
    return hit


def _channel_orders(channel: Channel, excitation: Excitation, orders, sigma_s,
                    omega_min_rad_s: float = OMEGA_MIN_RAD_S, theta_of_t=None):
    t = excitation.t_s
    theta_of_t = excitation.theta_at if theta_of_t is None else theta_of_t
    dem = demodulate_decimated(channel, theta_of_t, (float(t[0]), float(t[-1])), orders,
                               sigma_s, t)
    amp = 2j * dem.z
    ok = dem.support >= MIN_SUPPORT
    amp[~ok] = np.nan
    # an order above Nyquist reads its alias: not a measurement
    resolved = below_nyquist(orders, excitation.omega_rad_s, channel.rate_hz, omega_min_rad_s)
    amp[~resolved] = np.nan
    if 1.0 in orders:
        ok = ok & resolved[:, orders.index(1.0)]
    return amp, ok


def order_amplitudes(
    recording: Recording,
    window: PassWindow,
    excitation: Excitation,
    orders: tuple[float, ...] = ORDERS,
    omega_min_rad_s: float = OMEGA_MIN_RAD_S,
) -> OrderAmplitudes:
    """Complex order amplitudes of the three accelerometers over a pass.

    Parameters
    ----------
    recording : Recording
    window : PassWindow
        The pass; only samples inside the excitation's frames are used.
    excitation : Excitation
        From :func:`pipeline.tracking.track_excitation`; its frames are the
        output frames.
    orders : tuple of float
        Orders of the excitation (multiples of 0.5).
    omega_min_rad_s : float
        Lowest speed the low-pass is designed for (rad/s), see the module notes.

    Returns
    -------
    OrderAmplitudes
        Amplitudes (m/s^2, complex) NaN where a channel's support is too thin
        or the order lies above the channel's Nyquist frequency (see the module notes);
        ``valid`` is True where the drum has support and vibration is on.
        A missing frame channel is ``None``; a missing drum gives all-NaN and
        ``valid`` False.
    """
    sigma = order_sigma_s(omega_min_rad_s)
    n = excitation.t_s.size
    out: dict[str, np.ndarray | None] = {}
    valid = excitation.vibrating.copy()
    noise = float("nan")
    # the phase and its order exponentials computed once for the three
    # channels and the noise orders (one sample grid in a log)
    theta_of_t = OrderMixer(excitation.phase_spline(), also=NOISE_ORDERS)
    for field, name in _CHANNELS:
        ch = recording.channels.get(name)
        if ch is None:
            out[field] = None if field != "drum_mps2" else np.full((n, len(orders)), np.nan + 0j)
            if field == "drum_mps2":
                valid[:] = False
            continue
        amp, ok = _channel_orders(ch, excitation, tuple(float(k) for k in orders), sigma,
                                  omega_min_rad_s, theta_of_t)
        amp[~excitation.vibrating] = np.nan
        out[field] = amp
        if field == "drum_mps2":
            valid &= ok
            noise = _noise_power(ch, excitation, sigma, omega_min_rad_s, theta_of_t, valid)
    return OrderAmplitudes(excitation.t_s, tuple(float(k) for k in orders), out["drum_mps2"],
                           out["front_mps2"], out["rear_mps2"], valid,
                           gaussian_bandwidth_hz(sigma), noise)


def _noise_power(channel: Channel, excitation: Excitation, sigma, omega_min_rad_s, theta_of_t,
                 valid) -> float:
    """``E|A_n|^2`` of the channel's noise in an order's band: the median over
    frames fast enough (``NOISE_OMEGA_MIN_RAD_S``) of the noise orders' power,
    over ``ln 2`` (complex Gaussian noise), robust to a tone crossing one of them."""
    fast = valid & (excitation.omega_rad_s >= NOISE_OMEGA_MIN_RAD_S)
    if np.count_nonzero(fast) < 10:
        return float("nan")
    amp, _ = _channel_orders(channel, excitation, NOISE_ORDERS, sigma, omega_min_rad_s,
                             theta_of_t)
    p = np.abs(amp[fast]) ** 2
    p = p[np.isfinite(p)]
    return float(np.median(p) / np.log(2.0)) if p.size >= 10 else float("nan")


def sensor_corrected(orders: OrderAmplitudes, excitation: Excitation,
                     machine) -> OrderAmplitudes:
    """The order amplitudes of the accelerations themselves: each channel's
    order ``k`` divided by its declared sensor chain's response at ``k f``
    (:mod:`pipeline.model.sensor_response`), amplitude and phase.

    The drum's chain is its mount and the logger's low-pass, a frame sensor's
    the low-pass alone, so the lift-off indicator, the chassis motion and the
    stiffness track all read corrected orders. The drum's noise power is
    divided by the chain's power gain at order 1 (median over the frames),
    the band the track uses it in. Undeclared: ``orders`` itself, untouched.

    Parameters
    ----------
    orders : OrderAmplitudes
        From :func:`order_amplitudes`, on ``excitation``'s frames.
    excitation : Excitation
        Its ``omega_rad_s`` gives each frame's frequency.
    machine : pipeline.model.Machine or None
        The ``drum_sensor_*`` and ``logger_lowpass_*`` keys.

    Returns
    -------
    OrderAmplitudes
    """
    if not drum_chain_declared(machine):
        return orders
    f = np.nan_to_num(np.asarray(excitation.omega_rad_s, float)) / (2.0 * np.pi)
    fk = f[:, None] * np.asarray(orders.orders, float)[None, :]
    h_drum = drum_response(machine, fk)
    h_frame = frame_response(machine, fk)
    lowpass = lowpass_declared(machine)
    frame = lambda a: a / h_frame if a is not None and lowpass else a  # noqa: E731
    noise = orders.drum_noise_power
    if np.isfinite(noise) and 1.0 in orders.orders:
        gain = np.abs(h_drum[excitation.vibrating, orders.order_index(1.0)]) ** 2
        noise = noise / float(np.median(gain)) if gain.size else noise
    return replace(orders, drum_mps2=orders.drum_mps2 / h_drum,
                   front_mps2=frame(orders.front_mps2), rear_mps2=frame(orders.rear_mps2),
                   drum_noise_power=noise)
