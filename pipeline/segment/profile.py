"""Vibration on/off and the run-up, steady and run-down parts of a speed-like level.

Works on any irregular series ``x(t)`` that rises with the vibrator speed: the
speed pickup (rpm) or the drum-acceleration energy turned into a speed proxy.
NaN samples are gaps: they never change the on/off state, so a pickup dropout
cannot split a pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: The tight band must be reached this soon after the wide one, else the wide
#: band's edge stands (the wander may sit at its extreme there) (s).
TIGHT_SEARCH_S = 1.5


@dataclass(frozen=True)
class ProfileSettings:
    """Thresholds of the on/off and sub-window detection.

    Attributes
    ----------
    on_frac, off_frac : float
        Vibration turns on above ``on_frac`` and off below ``off_frac`` of the
        file's operating level (hysteresis: noise near one threshold cannot chatter).
    min_on_s : float
        Shorter on-intervals are spikes, not passes (s).
    merge_off_s : float
        Off-intervals shorter than this between two on-intervals are dropouts
        and are merged; a real stop and restart of the eccentric takes seconds (s).
    band_frac : float
        Steady operation: within this fraction of the pass's operating level.
    min_steady_s : float
        A steady part shorter than this is not one (the pass only peaked) (s).
    hold_s : float
        The level must stay in the band this long to count as settled (s).
    edge_frac : float
        Least rise above the idle level that marks the start of the run-up and
        the end of the run-down, as a fraction of the operating level.
    tight_band_min_frac : float
        Least half-width of the tight band refining the steady edges.
    """

    on_frac: float = 0.15
    off_frac: float = 0.08
    min_on_s: float = 2.0
    merge_off_s: float = 1.5
    band_frac: float = 0.02
    min_steady_s: float = 1.0
    hold_s: float = 0.5
    edge_frac: float = 0.005
    tight_band_min_frac: float = 0.005


@dataclass(frozen=True)
class OnInterval:
    """Vibration on from sample ``i_on`` to sample ``i_off`` (indices into the valid series).

    ``open_start`` / ``open_end``: already on at the first sample / still on at the last.
    """

    i_on: int
    i_off: int
    open_start: bool
    open_end: bool


@dataclass(frozen=True)
class Profile:
    """Sub-windows of one pass found on a level series (times in s)."""

    t_rise_s: float
    t_fall_s: float
    run_up: tuple[float, float] | None
    steady: tuple[float, float] | None
    run_down: tuple[float, float] | None
    operating_level: float
    notes: tuple[str, ...]


def operating_level(x: np.ndarray, n_sustained: int = 1) -> float:
    """Robust operating level: median of the top part of the finite samples.

    The top is the highest level held by at least ``n_sustained`` samples
    (so a few spikes cannot set it, and one short pass in a long idle log
    still can); the top part is everything above half of it, and a second
    median within +-5 % of the first drops the ramp samples in the top part.
    """
    v = x[np.isfinite(x)]
    if v.size == 0:
        return float("nan")
    k = min(max(int(n_sustained), 1), v.size)
    top = float(np.partition(v, v.size - k)[v.size - k])
    if top <= 0:
        return 0.0
    m = float(np.median(v[v >= 0.5 * top]))
    near = v[np.abs(v - m) <= 0.05 * m]
    return float(np.median(near)) if near.size else m


def samples_in(t: np.ndarray, duration_s: float) -> int:
    """About how many samples of the irregular series ``t`` fall in ``duration_s``."""
    if t.size < 2:
        return 1
    return max(1, int(duration_s / float(np.median(np.diff(t)))))


def on_intervals(t: np.ndarray, x: np.ndarray, on_level: float, off_level: float,
                 settings: ProfileSettings) -> list[OnInterval]:
    """Hysteresis on/off over finite samples ``x(t)``; short dropouts merged, spikes dropped.

    ``t`` and ``x`` hold only finite samples, ``t`` increasing.
    """
    n = x.size
    if n == 0:
        return []
    # Hysteresis, vectorized: each sample takes the state of the last sample
    # that was decisively above ``on_level`` or below ``off_level``.
    mark = np.where(x > on_level, 1, np.where(x < off_level, 0, -1))
    last = np.maximum.accumulate(np.where(mark >= 0, np.arange(n), -1))
    state = np.where(last >= 0, mark[np.maximum(last, 0)], 0).astype(bool)
    raw = [[int(a), int(b)] for a, b in _runs(state)]
    for seg in raw:  # the off sample ends the interval, as the pickup saw it
        if seg[1] < n - 1:
            seg[1] += 1
    merged: list[list[int]] = []
    for seg in raw:
        # Off time as the off readings show it: a NaN gap after a zero reading
        # is no evidence of a stop.
        if merged and t[seg[0] - 1] - t[merged[-1][1]] < settings.merge_off_s:
            merged[-1][1] = seg[1]
        else:
            merged.append(seg)
    out = []
    for i0, i1 in merged:
        open_start = i0 == 0 and x[0] > on_level
        open_end = i1 == n - 1 and x[-1] >= off_level
        if t[i1] - t[i0] < settings.min_on_s and not (open_start or open_end):
            continue
        out.append(OnInterval(i0, i1, open_start, open_end))
    return out


def drop_dropouts(t: np.ndarray, x: np.ndarray, low: float, floor: float,
                  max_s: float) -> np.ndarray:
    """Mask of readings to keep: short sudden drops to near zero are pickup dropouts.

    A run of readings below ``low`` lasting less than ``max_s`` is a dropout
    when the readings on both sides are above ``floor`` and more than twice the
    run's highest reading: the eccentric's inertia cannot stop and restart it
    that fast. A real stop ends in a slow run-down and restarts from rest.
    """
    keep = np.ones(x.size, dtype=bool)
    for r0, r1 in _runs(x < low):
        if r0 == 0 or r1 == x.size - 1 or t[r1] - t[r0] >= max_s:
            continue
        top = float(np.max(x[r0:r1 + 1]))
        side = min(x[r0 - 1], x[r1 + 1])
        if side > floor and side > 2.0 * top:
            keep[r0:r1 + 1] = False
    return keep


def _cross(t: np.ndarray, x: np.ndarray, i: int, level: float) -> float:
    """Time where ``x`` crosses ``level`` between samples ``i-1`` and ``i`` (linear)."""
    if i <= 0:
        return float(t[0])
    x0, x1 = x[i - 1], x[i]
    if x1 == x0:
        return float(t[i])
    f = min(max((level - x0) / (x1 - x0), 0.0), 1.0)
    return float(t[i - 1] + f * (t[i] - t[i - 1]))


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[i0, i1]`` (inclusive) of consecutive True."""
    if not mask.any():
        return []
    d = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1, strict=True))


def pass_profile(t: np.ndarray, x: np.ndarray, lo: int, hi: int, idle_level: float,
                 idle_edge: float, settings: ProfileSettings, t_lo_s: float,
                 t_hi_s: float) -> Profile | None:
    """Run-up, steady and run-down of the pass whose vibration is on in samples ``lo..hi``.

    Parameters
    ----------
    t, x : ndarray
        Finite samples of the level, ``t`` increasing (s).
    lo, hi : int
        First and last sample where vibration is on.
    idle_level : float
        Level with vibration off.
    idle_edge : float
        Least level that is clearly not idle (idle plus its noise).
    settings : ProfileSettings
    t_lo_s, t_hi_s : float
        The run-up may not start before ``t_lo_s`` nor the run-down end after
        ``t_hi_s`` (the neighbouring passes, the markers or the file).

    Returns
    -------
    Profile or None
        None when the interval has no samples.
    """
    i_lo = int(np.searchsorted(t, t_lo_s, side="left"))
    i_hi = int(np.searchsorted(t, t_hi_s, side="right")) - 1
    lo, hi = max(lo, i_lo), min(hi, i_hi)
    if hi < lo:
        return None
    notes: list[str] = []
    op = operating_level(x[lo:hi + 1], samples_in(t, settings.min_steady_s))
    edge = max(idle_level + settings.edge_frac * op, idle_edge)
    i, t_rise, rise_cut, j, t_fall, fall_cut = _edges(t, x, lo, hi, i_lo, i_hi, edge,
                                                      t_lo_s, t_hi_s)
    tt, xx = t[i:j + 1], x[i:j + 1]
    band = settings.band_frac * op
    in_band = np.abs(xx - op) <= band
    runs = [(r0, r1) for r0, r1 in _runs(in_band) if tt[r1] - tt[r0] >= settings.hold_s]
    steady = None
    if runs and tt[runs[-1][1]] - tt[runs[0][0]] >= settings.min_steady_s:
        s0, s1 = runs[0][0], runs[-1][1]
        k0, k1, t_s0, t_s1 = _steady_ends(tt, xx, op, s0, s1, band, settings)
        start_cut, end_cut = rise_cut and k0 == 0, fall_cut and k1 == xx.size - 1
        t_s0, t_s1 = (t_rise if start_cut else t_s0), (t_fall if end_cut else t_s1)
        steady = (t_s0, t_s1)
        run_up = (t_rise, t_s0) if t_s0 - t_rise > 0.0 and not start_cut else None
        run_down = (t_s1, t_fall) if t_fall - t_s1 > 0.0 and not end_cut else None
        n_out = int(np.count_nonzero(~in_band[s0:s1 + 1]))
        if n_out:
            notes.append(f"steady: {n_out} of {s1 - s0 + 1} samples outside the "
                         f"{100 * settings.band_frac:.0f} % band")
    else:
        t_peak = float(tt[int(np.argmax(xx))])
        notes.append("steady: missing, the level never settled at an operating value")
        run_up = (t_rise, t_peak) if t_peak > t_rise and not rise_cut else None
        run_down = (t_peak, t_fall) if t_fall > t_peak and not fall_cut else None
    notes += _ramp_notes(run_up, rise_cut, run_down, fall_cut)
    return Profile(t_rise, t_fall, run_up, steady, run_down, op, tuple(notes))


def _edges(t, x, lo: int, hi: int, i_lo: int, i_hi: int, edge: float, t_lo_s: float,
           t_hi_s: float):
    """Where the level really leaves idle and returns to it (markers may bracket
    idle time): first and last sample above ``edge``, the crossing times (s),
    and whether the window's start or end cut them."""
    i = lo
    while i > i_lo and x[i - 1] > edge:
        i -= 1
    rise_cut = i == i_lo and x[i] > edge
    t_rise = float(t_lo_s) if rise_cut else _cross(t, x, i, edge)
    j = hi
    while j < i_hi and x[j + 1] > edge:
        j += 1
    fall_cut = j == i_hi and x[j] > edge
    t_fall = float(t_hi_s) if fall_cut else _cross(t[::-1], x[::-1], t.size - 1 - j, edge)
    return i, t_rise, rise_cut, j, t_fall, fall_cut


def _steady_ends(tt, xx, op: float, s0: int, s1: int, band: float,
                 settings: ProfileSettings) -> tuple[int, int, float, float]:
    """The steady part's first and last samples in the tight band, and its
    start and end times (s), within the band's runs ``s0..s1``.

    Tight band from the steady part's own spread: the 2 % band is entered
    well before a smooth ramp really ends.
    """
    dev = xx[s0:s1 + 1] - op
    spread = 1.4826 * float(np.median(np.abs(dev - np.median(dev))))
    tight = min(max(4.0 * spread, settings.tight_band_min_frac * op), band)
    in_tight = np.abs(xx - op) <= tight
    k0 = s0 + int(np.argmax(in_tight[s0:s1 + 1]))
    k1 = s1 - int(np.argmax(in_tight[s0:s1 + 1][::-1]))
    if tt[k0] - tt[s0] > TIGHT_SEARCH_S:
        k0 = s0
    if tt[s1] - tt[k1] > TIGHT_SEARCH_S:
        k1 = s1
    t_s0 = float(tt[0]) if k0 == 0 else _cross(tt, xx, k0, op - tight
                                               if xx[k0 - 1] < op else op + tight)
    if k1 == xx.size - 1:
        t_s1 = float(tt[-1])
    else:
        lvl = op - tight if xx[k1 + 1] < op else op + tight
        t_s1 = _cross(tt[::-1], xx[::-1], xx.size - 1 - k1, lvl)
    return k0, k1, t_s0, t_s1


def _ramp_notes(run_up, rise_cut: bool, run_down, fall_cut: bool) -> list[str]:
    notes = []
    if run_up is None:
        notes.append("run_up: missing, vibration already on at the start of the window")
    elif rise_cut:
        notes.append("run_up: cut by the start of the window")
    if run_down is None:
        notes.append("run_down: missing, vibration still on at the end of the window")
    elif fall_cut:
        notes.append("run_down: cut by the end of the window")
    return notes
