"""Compaction-meter indicators from the drum's order amplitudes, and lift-off.

With ``A_k`` the magnitude of the drum acceleration at order ``k``:

- CMV, Compaction Meter Value (Geodynamik; Thurner and Sandström 1980, as
  summarized in Mooney et al. 2010, NCHRP Report 676):
  ``CMV = C A_2 / A_1`` with ``C = 300``. Vendors scale differently (the
  constant is chosen per machine by some, and the acceleration may be
  band-filtered first); values compare across machines only roughly.
- RMV, Resonance Meter Value (Geodynamik, the drum-jump companion of CMV;
  Adam 1996, Mooney et al. 2010): ``RMV = C A_0.5 / A_1`` with the same
  ``C = 300``. Some sources quote the bare ratio ``A_0.5 / A_1``; the scaled
  form is used here so that CMV and RMV share units.
- CCV, Compaction Control Value (Sakai; Scherocman, Rakowski and Uchiyama
  2007): ``CCV = 100 (A_0.5 + A_1.5 + A_2 + A_2.5 + A_3) / (A_0.5 + A_1)``.

Lift-off, from the data's signature (not from a fitted model). The contact
force is ``F_c = W + m1 a_drum - F_ecc`` (mount forces neglected: the mounts
are two orders softer than the soil). ``F_ecc`` is purely order 1, so every
other order of ``F_c`` is ``m1 A_k``, observable without the eccentric's angle.
A drum in contact on a linear soil has a sinusoidal ``F_c``; a drum that loses
contact has ``F_c`` clipped at zero, a pulse train whose harmonics and
sub-harmonics are a sizeable fraction of its mean ``W``. So lift-off is
flagged where

1. the contact-force distortion ``m1 sum_{k != 1} A_k / W`` exceeds
   ``DISTORTION_THRESHOLD`` (CMV, RMV and CCV rise with it), and
2. the drum's peak downward acceleration, rebuilt from its orders over two
   excitation cycles, exceeds ``W / m1``: in flight above resonance the drum
   falls under ``F_ecc - W`` around the eccentric's lowest point, so a drum
   that never accelerates down faster than ``W / m1`` has not left the soil,

both holding for at least ``MIN_LIFTOFF_S``. A linear (bilateral) log has no
distortion, whatever its amplitude, and stays quiet; the model-based "contact
force would go negative at the fitted k1" is the fit's warning, not this.

What the indicator cannot judge (:func:`judged_indicators`):

- frames whose kernel holds clipped drum samples: a sample at the rail, or
  masked there, distorts every order (clipping is the sensor's limit, no
  evidence of lift-off), so they are left out;
- orders the channel does not resolve (at or near Nyquist) or onto which a
  harmonic of the excitation folds (:func:`pipeline.tracking.orders.folded_onto`):
  they are left out of the distortion, which is then a lower bound. Lift-off
  it still finds stands; where it finds none, the frame was only partly judged.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.ndimage import binary_opening, gaussian_filter1d

from ..recording import FLAG_CLIPPED, Channel, PassWindow
from ..results.spectral import Indicators
from ..results.tracking import Excitation, OrderAmplitudes
from ..tracking.orders import (
    FOLD_HARMONICS,
    NOISE_ORDERS,
    OMEGA_MIN_RAD_S,
    below_nyquist,
    folded_onto,
    order_sigma_s,
)

CMV_C = 300.0
RMV_C = 300.0
#: Contact-force distortion (sum of non-unit orders times m1, over W) above
#: which the contact force is judged clipped. A contact force clipped half the
#: time (a half-wave rectified sine of mean W) has its order 2 alone at 0.67 W;
#: linear contact has none, so 0.3 leaves room for a stiffening soil in contact.
DISTORTION_THRESHOLD = 0.08
#: Shortest lift-off episode reported (s).
MIN_LIFTOFF_S = 0.2
#: Phase samples over two excitation cycles for the peak acceleration.
_N_PHASE = 128


#: Noise power removed from each order before it counts as distortion, in
#: multiples of the measured noise power: pure noise exceeds 4 times its mean
#: power in 1.8 % of the frames (exponential), and the 0.2 s run the decision
#: needs makes a noise-made lift-off vanishingly rare.
NOISE_FACTOR = 4.0


def _mag(orders: OrderAmplitudes, k: float) -> np.ndarray:
    return np.abs(orders.drum_mps2[:, orders.order_index(k)])


def _excess(orders: OrderAmplitudes, k: float) -> np.ndarray:
    """``|A_k|`` with the sensor noise's share of its band taken out (m/s^2)."""
    a = _mag(orders, k)
    p = orders.drum_noise_power
    if not np.isfinite(p):
        return a
    return np.sqrt(np.maximum(a**2 - NOISE_FACTOR * p, 0.0))


def peak_downward_accel(orders: OrderAmplitudes) -> np.ndarray:
    """``-min a(t)`` of the drum over two cycles rebuilt from its orders (m/s^2)."""
    phi = np.linspace(0.0, 4.0 * np.pi, _N_PHASE, endpoint=False)
    k = np.asarray(orders.orders, dtype=float)
    basis = np.exp(1j * k[:, None] * phi[None, :])  # (n_orders, n_phase)
    a = np.imag(np.nan_to_num(orders.drum_mps2) @ basis)
    out = -a.min(axis=1)
    # orders the tracker could not resolve (above Nyquist) are left out; without
    # order 1 there is no waveform
    out[~np.isfinite(orders.drum_mps2[:, orders.order_index(1.0)])] = np.nan
    return out


def contact_distortion(orders: OrderAmplitudes, machine) -> np.ndarray:
    """``m1 sum_{k != 1} A_k / W``: non-unit orders of the contact force over its mean.

    Orders that are NaN while order 1 is finite (above the sensor's Nyquist
    frequency) are left out of the sum, which is then a lower bound.
    """
    others = [k for k in orders.orders if k != 1.0]
    s = np.nansum(np.stack([_excess(orders, k) for k in others]), axis=0)
    s = np.where(np.isfinite(_mag(orders, 1.0)), s, np.nan)
    return machine.m1_kg * s / machine.static_drum_load_n


def _median(x: np.ndarray, sel: np.ndarray) -> float:
    v = x[sel & np.isfinite(x)]
    return float(np.median(v)) if v.size else float("nan")


def indicators(orders: OrderAmplitudes, excitation: Excitation, window: PassWindow,
               machine) -> Indicators:
    """CMV, RMV, CCV and lift-off over a pass, and their steady-state values.

    Parameters
    ----------
    orders : OrderAmplitudes
        Drum order amplitudes (needs orders 0.5 to 3).
    excitation : Excitation
        For the vibration-on state at the frames.
    window : PassWindow
        Its ``steady`` sub-window gives the per-pass values (the whole
        vibrating pass when it has none).
    machine : pipeline.model.Machine or None
        ``m1_kg`` and the static drum load; without it lift-off is not judged
        (all False, fraction NaN).

    Returns
    -------
    Indicators
        Arrays on the orders' frames, NaN where the drum is invalid, vibration
        is off or the speed is below the order filter's design speed; ``liftoff_fraction`` over the steady frames;
        ``liftoff_first_s`` the first lift-off frame of the pass, or None.
    """
    t = orders.t_s
    if t.shape == excitation.t_s.shape and np.array_equal(t, excitation.t_s):
        on = excitation.vibrating
    else:
        on = np.interp(t, excitation.t_s, excitation.vibrating.astype(float)) > 0.999
    a1 = _mag(orders, 1.0)
    w = excitation.omega_at(t)
    # below the order filter's design speed the half-orders are not resolved
    use = orders.valid & on & np.isfinite(a1) & (a1 > 0) & (w >= OMEGA_MIN_RAD_S)
    a05, a15, a2, a25, a3 = (_mag(orders, k) for k in (0.5, 1.5, 2.0, 2.5, 3.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        cmv = np.where(use, CMV_C * a2 / a1, np.nan)
        rmv = np.where(use, RMV_C * a05 / a1, np.nan)
        ccv = np.where(use, 100.0 * (a05 + a15 + a2 + a25 + a3) / (a05 + a1), np.nan)
    steady = use.copy()
    if window.steady is not None:
        steady &= (t >= window.steady[0]) & (t < window.steady[1])
    if machine is None:
        lift = np.zeros(t.size, bool)
        frac = float("nan")
    else:
        dist = contact_distortion(orders, machine)
        down = peak_downward_accel(orders)
        with np.errstate(invalid="ignore"):
            raw = use & (dist > DISTORTION_THRESHOLD) & (
                down > machine.static_drum_load_n / machine.m1_kg)
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        k = max(1, int(round(MIN_LIFTOFF_S / dt)))
        lift = binary_opening(raw, np.ones(k)) if raw.size >= k else np.zeros_like(raw)
        frac = float(lift[steady].mean()) if steady.any() else float("nan")
    first = float(t[np.argmax(lift)]) if lift.any() else None
    return Indicators(t, cmv, rmv, ccv, lift, _median(cmv, steady), _median(rmv, steady),
                      _median(ccv, steady), frac, first)


#: A frame is not judged when clipped drum samples carry more than this share
#: of its kernel weight. A sample of weight ``eps`` missing (or flattened) at a
#: peak of amplitude ``A`` gives each other order about ``2 eps A``, the five
#: non-unit orders ``10 eps A``; with ``A`` up to 5 ``W/m1`` that is ``50 eps``
#: in the distortion's units, under a tenth of ``DISTORTION_THRESHOLD`` for
#: ``eps < 1.6e-4``.
MAX_CLIPPED_WEIGHT = 1e-4


@dataclasses.dataclass(frozen=True)
class JudgedIndicators(Indicators):
    """:class:`Indicators` with what the lift-off indicator could not judge.

    Attributes
    ----------
    clipped : ndarray of bool
        Frames left out for clipped drum samples in their kernel.
    partial : ndarray of bool
        Frames judged on a part of the orders only (the others unresolved or
        folded onto): lift-off found there stands, its absence proves nothing.
    partial_why : str
        Those orders and their frequencies (Hz) at the steady speed, in words.
    resolution : str
        The same with the harmonics folding onto each order (the pass's warning).
    """

    clipped: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, bool))
    partial: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, bool))
    partial_why: str = ""
    resolution: str = ""


def clipped_frames(drum: Channel | None, t_s: np.ndarray,
                   sigma_s: float | None = None) -> np.ndarray:
    """Frames at ``t_s`` whose order kernel (Gaussian of ``sigma_s``, the
    order tracker's) puts more than ``MAX_CLIPPED_WEIGHT`` on clipped samples."""
    t_s = np.asarray(t_s, float)
    out = np.zeros(t_s.size, bool)
    if drum is None or t_s.size == 0:
        return out
    sigma_s = order_sigma_s() if sigma_s is None else sigma_s
    reach = 5.0 * sigma_s
    w = drum.window(float(t_s[0]) - reach, float(t_s[-1]) + reach)
    clip = (np.asarray(w.flags) & FLAG_CLIPPED) != 0
    if not clip.any():
        return out
    weight = gaussian_filter1d(clip.astype(float), sigma_s * w.rate_hz, mode="constant",
                               truncate=5.0)
    i = np.clip(np.round((t_s - w.t0_s) * w.rate_hz).astype(int), 0, clip.size - 1)
    return weight[i] > MAX_CLIPPED_WEIGHT


def clean_orders(orders, omega_rad_s: np.ndarray, rate_hz: float) -> np.ndarray:
    """Mask (n_frames, n_orders): resolved at ``rate_hz`` and no harmonic folded onto."""
    return (below_nyquist(orders, omega_rad_s, rate_hz)
            & ~folded_onto(orders, omega_rad_s, rate_hz))


def _hz_list(items) -> str:
    """``a, b and c`` of the items' texts."""
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _resolution(rate_hz: float, f_hz: float, orders) -> tuple[list, dict]:
    """The orders not resolved at ``rate_hz``, and per resolved order the
    harmonics (1 to ``FOLD_HARMONICS``) folding onto it, at excitation ``f_hz``."""
    res = below_nyquist(orders, np.array([2.0 * np.pi * f_hz]), rate_hz)[0]
    f_stop = 0.5 * OMEGA_MIN_RAD_S / (2.0 * np.pi)
    lost = [k for k, ok in zip(orders, res, strict=True) if not ok]
    folds: dict[float, list[int]] = {}
    for k in (k for k, ok in zip(orders, res, strict=True) if ok):
        for h in range(1, FOLD_HARMONICS + 1):
            ms = range(1, int(np.ceil(FOLD_HARMONICS * f_hz / rate_hz)) + 2)
            if any(abs(abs(h * f_hz - m * rate_hz) - k * f_hz) < f_stop for m in ms):
                folds.setdefault(k, []).append(h)
    return lost, folds


def resolution_note(rate_hz: float, omega_rad_s: float, channel: str, orders,
                    short: bool = False) -> str:
    """The orders ``rate_hz`` does not resolve, and the harmonics folding onto
    the others, at the excitation ``omega_rad_s``, with their frequencies (Hz);
    empty when every order is clean. ``short``: the orders only."""
    f = omega_rad_s / (2.0 * np.pi)
    if not np.isfinite(f) or f <= 0:
        return ""
    lost, folds = _resolution(rate_hz, f, tuple(orders))
    if not lost and not folds:
        return ""
    parts = []
    if lost:
        parts.append(f"order(s) {_hz_list([f'{k:g} ({k * f:.1f} Hz)' for k in lost])} not "
                     f"resolved (at or near the Nyquist frequency {0.5 * rate_hz:g} Hz)")
    for k, hs in sorted(folds.items()):
        by = "" if short else " by harmonic(s) " + _hz_list([f"{h} ({h * f:.1f} Hz)"
                                                          for h in hs])
        parts.append(f"order {k:g} ({k * f:.1f} Hz) folded onto{by}")
    return f"{channel} sampled at {rate_hz:g} Hz, excitation {f:.1f} Hz: " + ", ".join(parts)


def _speed_of(excitation: Excitation, window: PassWindow, t_s: np.ndarray) -> float:
    """The pass's steady excitation frequency (rad/s), else its top one."""
    w = excitation.omega_at(t_s)
    on = np.interp(t_s, excitation.t_s, excitation.vibrating.astype(float)) > 0.999
    if window.steady is not None:
        st = on & (t_s >= window.steady[0]) & (t_s < window.steady[1])
        if st.any():
            return float(np.median(w[st]))
    return float(np.max(w[on])) if on.any() else float("nan")


def judged_indicators(orders: OrderAmplitudes, excitation: Excitation, window: PassWindow,
                      machine, drum: Channel | None
                      ) -> tuple[OrderAmplitudes, JudgedIndicators]:
    """The indicators judged only where the data allow (module notes).

    Returns the orders with the frames holding clipped drum samples not
    ``valid`` (their order 1 is biased too: a masked peak sample lowers it by
    about the masked share of the kernel), and the indicators without those
    frames and without the unresolved or folded-onto orders.
    """
    t = np.asarray(orders.t_s, float)
    clipped = clipped_frames(drum, t)
    w = excitation.omega_at(t)
    kept = dataclasses.replace(orders, valid=np.asarray(orders.valid, bool) & ~clipped)
    if drum is None:
        ind = indicators(kept, excitation, window, machine)
        return kept, JudgedIndicators(**vars(ind), clipped=clipped,
                                      partial=np.zeros(t.size, bool))
    clean = clean_orders(orders.orders, w, drum.rate_hz)
    amp = np.array(orders.drum_mps2, copy=True)
    unit = np.array([k == 1.0 for k in orders.orders])
    amp[~clean & ~unit[None, :]] = np.nan  # order 1 stays: the waveform needs it
    lift = indicators(dataclasses.replace(kept, drum_mps2=amp), excitation, window, machine)
    # CMV, RMV and CCV as the orders read (the warning names the folded ones);
    # lift-off from the clean orders alone
    ind = dataclasses.replace(indicators(kept, excitation, window, machine),
                              liftoff=lift.liftoff, liftoff_fraction=lift.liftoff_fraction,
                              liftoff_first_s=lift.liftoff_first_s)
    noise_clean = clean_orders(NOISE_ORDERS, w, drum.rate_hz)
    partial = ~(clean.all(axis=1) & noise_clean.all(axis=1))
    f_op = _speed_of(excitation, window, t)
    every = tuple(orders.orders) + NOISE_ORDERS
    where = f"{drum.name} in t={window.t_start_s:.3f}..{window.t_end_s:.3f} s"
    return kept, JudgedIndicators(
        **vars(ind), clipped=clipped, partial=partial,
        partial_why=resolution_note(drum.rate_hz, f_op, drum.name, every, short=True),
        resolution=resolution_note(drum.rate_hz, f_op, where, every))
