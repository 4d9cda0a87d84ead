"""The eccentric's phase pulse as read: checked, ordered, bad pulses named.

Contract v2's ``/vibrator/phase`` (one ``roller.PhasePulse`` per revolution) or
a CSV ``phase_pulse`` column (1 in the row nearest each pulse, else 0) become
``Recording.phase_pulse_t_s``: pulse instants in seconds from time zero, as
logged (the machine's ``phase_pulse_delay_s`` is taken off by the tracker).

What a logger gets wrong, and what is done, each with one warning naming the
file, the channel and the first time concerned, keeping every good pulse:

- pulses timed far outside the file's data (a zero or broken stamp): left out;
- pulses out of time order: sorted;
- duplicates (the same stamp twice, or a second pulse within a quarter of the
  local revolution period, a bouncing switch): the later one left out;
- gaps (a spacing about twice or more that of the steady pulses on both sides,
  missed pulses): kept as they are, the tracker counts the revolutions across.
"""

from __future__ import annotations

import numpy as np

from ..recording import Recording

#: Pulses timed this far outside the file's data are not believed (s).
STRAY_S = 60.0
#: A pulse closer than this fraction of the local period to the previous one
#: is a repeat of it (a real speed change is never that abrupt).
DUPLICATE_FRACTION = 0.25
#: A spacing this many times its neighbours' (both alike) means missed pulses.
GAP_FACTOR = 1.7
#: Neighbouring spacings within this relative difference count as steady.
STEADY_TOLERANCE = 0.2
#: Spacings longer than this are a shaft turning too slowly to judge gaps (s):
#: no vibrator runs steadily below 5 Hz.
SLOWEST_PERIOD_S = 0.2


def _local_period(t_s: np.ndarray) -> np.ndarray:
    """Median of the 7 spacings around each spacing (s), the ends repeated."""
    d = np.diff(t_s)
    if d.size == 0:
        return np.zeros(0)
    half = 3
    padded = np.pad(d, half, mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1)
    return np.median(windows, axis=1)


def _drop_duplicates(t_s: np.ndarray, rec: Recording, channel: str) -> np.ndarray:
    """Leave out repeats: a spacing of zero, or below DUPLICATE_FRACTION of the local period."""
    keep = np.ones(t_s.size, dtype=bool)
    if t_s.size < 2:
        return t_s
    d = np.diff(t_s)
    # the median of the spacings around: a repeat's two short spacings do not move it
    dup = (d <= 0) | (d < DUPLICATE_FRACTION * _local_period(t_s))
    keep[1:] = ~dup
    if dup.any():
        first = float(t_s[1:][dup][0])
        rec.warn(f"{int(dup.sum())} duplicate phase pulse(s) (same time, or within "
                 f"{DUPLICATE_FRACTION:g} of a revolution of the one before) left out",
                 channel, first)
    return t_s[keep]


def _warn_gaps(t_s: np.ndarray, rec: Recording, channel: str) -> None:
    """Name spacings of two or more steady revolutions: missed pulses."""
    if t_s.size < 4:
        return
    d = np.diff(t_s)
    before, here, after = d[:-2], d[1:-1], d[2:]
    around = 0.5 * (before + after)
    steady = (np.abs(before - after) <= STEADY_TOLERANCE * around) & (around < SLOWEST_PERIOD_S)
    gap = steady & (here > GAP_FACTOR * around)
    if gap.any():
        i = np.flatnonzero(gap)
        missed = int(np.sum(np.round(here[i] / around[i]) - 1))
        rec.warn(f"{i.size} gap(s) in the phase pulses (about {missed} pulse(s) missed); "
                 "the revolutions across each are counted from the speed", channel,
                 float(t_s[1:-1][i[0]]))


def checked_pulses(t_s: np.ndarray, rec: Recording, channel: str,
                   data_end_s: float) -> np.ndarray:
    """Pulse instants fit for the tracker, with a warning for each kind of fault.

    Parameters
    ----------
    t_s : ndarray
        Pulse instants as read (s from the recording's time zero), in file order.
    rec : Recording
        Receives the warnings (it names the file).
    channel : str
        The topic or column the pulses came from, for the warnings.
    data_end_s : float
        End of the file's other data (s), to tell stray stamps.

    Returns
    -------
    ndarray
        Finite, strictly increasing instants (s).
    """
    t = np.asarray(t_s, dtype=float)
    bad = ~np.isfinite(t) | (t < -STRAY_S) | (t > data_end_s + STRAY_S)
    if bad.any():
        i = int(np.argmax(bad))
        near = float(t[i - 1]) if i > 0 and np.isfinite(t[i - 1]) else None
        rec.warn(f"{int(bad.sum())} phase pulse(s) timed more than {STRAY_S:g} s outside "
                 f"the file's data (0 to {data_end_s:.3f} s) left out"
                 + ("" if near is None else "; the time is the pulse before the first"),
                 channel, near)
        t = t[~bad]
    back = np.diff(t) < 0
    if back.any():
        rec.warn(f"{int(back.sum())} phase pulse(s) out of time order; sorted", channel,
                 float(t[1:][back][0]))
        t = np.sort(t, kind="stable")
    t = _drop_duplicates(t, rec, channel)
    _warn_gaps(t, rec, channel)
    return t


def pulses_from_column(t_s: np.ndarray, values: np.ndarray, rec: Recording,
                       channel: str) -> np.ndarray:
    """Pulse instants (s) from a 0/1 column: each row that is 1 after a 0.

    A switch held closed over several rows is one pulse, at its first row;
    empty cells are no pulse; values other than 0 and 1 are warned about and
    read as a pulse when above 0.5.

    Parameters
    ----------
    t_s : ndarray
        Row times (s from time zero), in time order.
    values : ndarray
        The column's values (NaN where empty).
    rec : Recording
    channel : str
        The column's name, for the warnings.
    """
    v = np.asarray(values, dtype=float)
    odd = np.isfinite(v) & (v != 0) & (v != 1)
    if odd.any():
        rec.warn(f"{int(odd.sum())} {channel} value(s) neither 0 nor 1; read as a pulse "
                 "where above 0.5", channel, float(t_s[odd][0]))
    on = np.nan_to_num(v, nan=0.0) > 0.5
    rising = on & ~np.concatenate(([False], on[:-1]))
    return np.asarray(t_s, dtype=float)[rising]
