"""How good the data inside one pass window are.

Clipping is judged here per pass as well as per file (:mod:`pipeline.io.clip`):
a sensor's rail may be met in some passes only, and the declared sensor range
(``drum_range_mps2``, ``frame_range_mps2``) is known once the machine is.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..io.clip import find_clipping, runs
from ..recording import (
    ACCEL_CHANNELS,
    FLAG_ABSURD,
    FLAG_CLIPPED,
    FLAG_CONFLICT,
    FLAG_DROPPED,
    FLAG_NAN,
    FLAG_TRUNCATED,
    Channel,
    PassWindow,
    Recording,
    SpeedSeries,
)
from ..results.segment import ChannelQuality, PassQuality

#: bad_data when more than this fraction of the drum channel is invalid in the
#: window (truncation excluded: that is the pass's ``incomplete``), or clipped.
MAX_DRUM_INVALID_FRAC = 0.20
MAX_DRUM_CLIPPED_FRAC = 0.05
#: A frame channel this invalid is as good as missing (the pass is reduced).
MAX_FRAME_INVALID_FRAC = 0.20
#: Speed coverage below this, or a gap longer than this, earns a note.
MIN_SPEED_COVERAGE = 0.8
MAX_SPEED_GAP_S = 1.0
DRUM = "drum_accel"
FRAME_CHANNELS = tuple(c for c in ACCEL_CHANNELS if c != DRUM)


def channel_quality(channel: Channel, t_start_s: float, t_end_s: float) -> ChannelQuality:
    """Flag fractions of ``channel`` over ``t_start_s <= t < t_end_s``."""
    w = channel.window(t_start_s, t_end_s)
    n = len(w)
    if n == 0:
        return ChannelQuality(channel.name, 0, 0.0, 0.0, 0.0, 0.0, 0.0, None, 0.0)
    f = w.flags

    def frac(flag: np.uint8) -> float:
        return np.count_nonzero(f & flag) / n

    bad = f != 0
    start, length = None, 0.0
    if bad.any():
        d = np.diff(np.concatenate(([0], bad.astype(np.int8), [0])))
        r0, r1 = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
        k = int(np.argmax(r1 - r0))
        start = float(w.t0_s + r0[k] / w.rate_hz)
        length = float((r1[k] - r0[k]) / w.rate_hz)
    return ChannelQuality(channel.name, n, frac(FLAG_NAN), frac(FLAG_DROPPED),
                          frac(FLAG_CLIPPED), frac(FLAG_TRUNCATED),
                          np.count_nonzero(bad) / n, start, length)


def speed_coverage(speed: SpeedSeries | None, t_start_s: float, t_end_s: float
                   ) -> tuple[float, float]:
    """Coverage of the window by valid pickup samples and its longest gap (s).

    Each valid sample covers half the nominal pickup interval (the median
    spacing of the file's valid samples) either side.
    """
    dur = t_end_s - t_start_s
    if speed is None or dur <= 0:
        return 0.0, max(dur, 0.0)
    tv = speed.t_s[np.isfinite(speed.rpm)]
    if tv.size < 2:
        return 0.0, dur
    h = 0.5 * float(np.median(np.diff(tv)))
    near = tv[(tv >= t_start_s - h) & (tv < t_end_s + h)]
    if near.size == 0:
        return 0.0, dur
    lo = np.clip(near - h, t_start_s, t_end_s)
    hi = np.clip(near + h, t_start_s, t_end_s)
    # Union of the sample intervals: sorted with equal widths, so each one only
    # overlaps its predecessor.
    prev_hi = np.concatenate(([t_start_s], hi[:-1]))
    covered = float(np.sum(np.maximum(hi - np.maximum(lo, prev_hi), 0.0)))
    # Gaps between consecutive valid samples (the neighbours outside included),
    # clipped to the window.
    i0 = max(int(np.searchsorted(tv, t_start_s, side="right")) - 1, 0)
    i1 = int(np.searchsorted(tv, t_end_s, side="left")) + 1
    ts = np.clip(tv[i0:i1], t_start_s, t_end_s)
    ts = np.concatenate(([t_start_s], ts, [t_end_s]))
    return min(covered / dur, 1.0), float(np.max(np.diff(ts)))


def pass_quality(recording: Recording, window: PassWindow) -> PassQuality:
    """Per-channel flag fractions, speed coverage and the bad_data verdict of one pass.

    bad_data when the drum channel is missing, empty in the window, more than
    20 % invalid (truncation not counted) or more than 5 % clipped. A missing or
    more than 20 % invalid frame channel makes the pass ``reduced`` (both:
    ``drum_only``), never bad_data.

    First flags the window's clipped samples in ``recording``
    (:func:`flag_pass_clipping`), so that every later stage leaves them out.
    """
    t0, t1 = window.t_start_s, window.t_end_s
    clip_warnings = flag_pass_clipping(recording, window)
    chans = tuple(channel_quality(recording.channels[name], t0, t1)
                  for name in ACCEL_CHANNELS if name in recording.channels)
    missing = tuple(name for name in ACCEL_CHANNELS if name not in recording.channels)
    by_name = {c.name: c for c in chans}
    notes: list[str] = []
    reasons: list[str] = []
    where = f"in the pass window t={t0:.3f}..{t1:.3f} s ({recording.iso(t0)})"
    drum = by_name.get(DRUM)
    if drum is None:
        reasons.append(f"{DRUM}: channel missing from the file: no k1 possible without the "
                       "drum accelerometer")
    elif drum.n_samples == 0:
        reasons.append(f"{DRUM}: no samples {where}")
    else:
        bad_frac = drum.invalid_frac - _truncated_only(recording.channels[DRUM], t0, t1)
        run = ""
        if drum.longest_invalid_start_s is not None:
            ts = drum.longest_invalid_start_s
            run = (f"; longest invalid run {drum.longest_invalid_s:.3f} s from t={ts:.3f} s "
                   f"({recording.iso(ts)})")
        if bad_frac > MAX_DRUM_INVALID_FRAC:
            reasons.append(f"{DRUM}: {100 * bad_frac:.1f} % of samples invalid"
                           f"{_causes(recording.channels[DRUM], t0, t1)} {where}{run}")
        if drum.clipped_frac > MAX_DRUM_CLIPPED_FRAC:
            reasons.append(f"{DRUM}: {100 * drum.clipped_frac:.1f} % of samples clipped "
                           f"(at the sensor's rail) {where}{run}")
    unusable = list(c for c in FRAME_CHANNELS if c in missing)
    for c in unusable:
        notes.append(f"{c}: channel missing; chassis motion from the remaining sensors")
    for c in FRAME_CHANNELS:
        q = by_name.get(c)
        if q is not None and (q.n_samples == 0 or q.invalid_frac > MAX_FRAME_INVALID_FRAC):
            unusable.append(c)
            notes.append(f"{c}: {100 * q.invalid_frac:.1f} % invalid {where}; "
                         "treated as missing")
    cov, gap = speed_coverage(recording.speed, t0, t1)
    if recording.speed is None:
        notes.append("no speed pickup: the excitation comes from the drum alone")
    elif cov < MIN_SPEED_COVERAGE or gap > MAX_SPEED_GAP_S:
        notes.append(f"speed pickup: {100 * cov:.1f} % coverage, longest gap {gap:.3f} s "
                     f"{where}")
    return PassQuality(window.index, chans, missing, cov, gap, bool(reasons),
                       "; ".join(reasons), bool(unusable), len(unusable) == len(FRAME_CHANNELS),
                       tuple(notes), clip_warnings)


def _range_of(machine, name: str) -> float:
    """The declared range of the channel's sensor (m/s^2), NaN when none."""
    key = "drum_range_mps2" if name == DRUM else "frame_range_mps2"
    try:
        v = float(getattr(machine, key, math.nan))
    except (TypeError, ValueError):
        return math.nan
    return v if math.isfinite(v) and v > 0 else math.nan


def flag_pass_clipping(recording: Recording, window: PassWindow) -> tuple[str, ...]:
    """Flag ``FLAG_CLIPPED`` on the accelerometer samples of the pass window
    that sit at their sensor's rail, however short each flat top
    (:func:`pipeline.io.clip.find_clipping`); the good samples beside stay.

    A channel whose flags cannot be written (compacted, a file's buffer) is
    replaced in ``recording.channels`` by a copy with writable flags.

    Returns
    -------
    tuple of str
        One warning per channel with clipped samples in the window (found
        here or when the file was read): the count, the rail values, the flat
        tops' lengths and the time span.
    """
    out = []
    for name in ACCEL_CHANNELS:
        ch = recording.channels.get(name)
        if ch is None:
            continue
        i0, i1 = ch.index_of(window.t_start_s), ch.index_of(window.t_end_s)
        f = ch.flags[i0:i1]
        rng = _range_of(recording.machine, name)
        mask, rails = find_clipping(ch.values[i0:i1], (f & ~FLAG_CLIPPED) == 0, rng)
        new = mask & ((f & FLAG_CLIPPED) == 0)
        if new.any():
            if not ch.flags.flags.writeable:
                ch = replace(ch, flags=np.array(ch.flags, np.uint8))
                recording.channels[name] = ch
            ch.flags[i0:i1][new] |= FLAG_CLIPPED
        clipped = (ch.flags[i0:i1] & FLAG_CLIPPED) != 0
        if clipped.any():
            rails = rails or _rails_of(ch.values[i0:i1], clipped)
            out.append(_clip_warning(recording, ch, i0, clipped, rails, rng))
    return tuple(out)


def _rails_of(values: np.ndarray, clipped: np.ndarray) -> tuple[float, ...]:
    v = values[clipped]
    return tuple(sorted({float(np.max(v)), float(np.min(v))}))


def _clip_warning(recording: Recording, ch: Channel, i0: int, clipped: np.ndarray,
                  rails: tuple[float, ...], range_mps2: float) -> str:
    s, e = runs(clipped)
    ta, tb = ch.t0_s + (i0 + s[0]) / ch.rate_hz, ch.t0_s + (i0 + e[-1] - 1) / ch.rate_hz
    declared = (f", the declared range {range_mps2:g} m/s^2" if math.isfinite(range_mps2)
                else "")
    return (f"{ch.name}: {int(clipped.sum())} sample(s) at the sensor's rail "
            f"({', '.join(f'{r:g}' for r in rails)} m/s^2{declared}) in {s.size} flat top(s) "
            f"of {int(np.min(e - s))} to {int(np.max(e - s))} sample(s), from t={ta:.3f} s "
            f"({recording.iso(ta)}) to t={tb:.3f} s, masked as clipped: clipping is the "
            "sensor's limit, no evidence of lift-off, and contact is judged without them")


def _truncated_only(channel: Channel, t0: float, t1: float) -> float:
    """Fraction of the window flagged only as truncated."""
    f = channel.window(t0, t1).flags
    return float(np.count_nonzero(f == FLAG_TRUNCATED) / f.size) if f.size else 0.0


#: Reasons for invalid samples that the usual words (missing, NaN) do not cover.
_CAUSES = ((FLAG_CONFLICT, "refused because two publishers of the channel disagree"),
           (FLAG_ABSURD, "absurd values beyond the sensor's reach"))


def _causes(channel: Channel, t0: float, t1: float) -> str:
    """`` (40.0 % refused because ...)``: the share of each unusual cause, if any."""
    f = channel.window(t0, t1).flags
    parts = [f"{100 * np.count_nonzero(f & flag) / f.size:.1f} % {why}"
             for flag, why in _CAUSES if f.size and np.any(f & flag)]
    return f" ({'; '.join(parts)})" if parts else ""
