"""Runs of flagged samples, and clipping: samples at a channel's rail.

A sensor driven past its range holds its extreme value. Its flat tops may be
long (many samples at the rail) or as short as one sample per cycle, when the
range lies just below the steady peak; either way the rail is the same value,
met cycle after cycle. So samples at the channel's largest or smallest valid
value are taken as clipped when they form a run of ``CLIP_RUN`` or more, or,
however short each run, when the value is met in ``MIN_RAIL_PEAKS`` or more
separate runs (cycle peaks): a steadily clipped drum meets it in every cycle,
hundreds of times a pass, and a resonance crossing clipped near its peak a few
dozen times.

Why ``MIN_RAIL_PEAKS`` separate peaks make a rail: a real signal's sampled
peaks scatter, by the sensor's noise (0.01 to 1 m/s^2 on a drum) and by the
sample phase (the top sample of a sine sampled ``N`` times a cycle lies up to
``1 - cos(pi/N)`` below the peak: 0.9 % at 24 samples a cycle), far more than
one step of the float32 samples (4e-6 m/s^2 at 50 m/s^2): the largest value
then occurs once. Even on an ADC of step ``q``, the number of peaks of ``n``
with amplitude scatter ``sigma`` that share the top step is about
``q sqrt(2 ln n) / sigma``; reaching 32 needs ``sigma < q / 7`` (``n`` = 1e4),
a peak steadier than a seventh of a converter step, which no drum gives. Only
a noise-free synthetic signal repeating itself exactly (a test's sawtooth, a
sine at a whole number of samples a cycle) meets its extreme that often.

Scanned a piece at a time, so a long channel needs no temporaries of its
own length. :func:`find_clipping` judges one pass's samples, against the
declared sensor range where there is one.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

#: Shortest run at the extreme value taken as clipping by itself.
CLIP_RUN = 3
#: Separate runs (cycle peaks) at one extreme value that make it a rail,
#: however short each run (module notes: the false-alarm reasoning).
MIN_RAIL_PEAKS = 32
#: A sensor at its rail may read a little off its nominal range (the logger's
#: scaling of the converter's full count): the same 2 % as
#: :data:`pipeline.io.limits.RANGE_MARGIN` allows beyond it.
RANGE_SCALING = 1.02
#: Samples scanned at once (bounds the temporaries).
SCAN_SAMPLES = 1 << 20

__all__ = ["CLIP_RUN", "MIN_RAIL_PEAKS", "RANGE_SCALING", "clip_mask", "clip_runs",
           "find_clipping", "runs"]


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    padded = np.zeros(mask.size + 2, dtype=np.int8)  # int8 keeps the temporaries small
    padded[1:-1] = mask
    d = np.diff(padded)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _rail_runs(values: np.ndarray, valid_of: Callable[[int, int], np.ndarray], rail: float,
               piece: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Every run of valid samples equal to ``rail``, scanned a piece at a time.

    ``valid_of(a, b)`` gives the validity of samples ``a:b``. A run crossing
    a piece boundary is joined, so the runs are those of the whole channel.
    """
    starts_all: list[np.ndarray] = []
    ends_all: list[np.ndarray] = []
    open_at: int | None = None  # start of a run reaching the end of the last piece
    n = values.size
    piece = piece or SCAN_SAMPLES
    for a in range(0, n, piece):
        b = min(n, a + piece)
        s, e = runs(valid_of(a, b) & (values[a:b] == rail))
        s, e = s + a, e + a
        if open_at is not None:
            if s.size and s[0] == a:
                s[0] = open_at
            else:
                s, e = np.r_[open_at, s], np.r_[a, e]
            open_at = None
        if e.size and e[-1] == b and b < n:
            open_at = int(s[-1])
            s, e = s[:-1], e[:-1]
        starts_all.append(s)
        ends_all.append(e)
    if not starts_all:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(starts_all), np.concatenate(ends_all)


def _rails(values: np.ndarray, valid_of: Callable[[int, int], np.ndarray],
           piece: int | None = None) -> tuple[float, float]:
    """Largest and smallest valid value (-inf, inf when none)."""
    hi, lo = -np.inf, np.inf
    piece = piece or SCAN_SAMPLES
    for a in range(0, values.size, piece):
        ok = valid_of(a, min(values.size, a + piece))
        v = values[a:a + piece]
        hi = max(hi, float(np.max(v, where=ok, initial=-np.inf)))
        lo = min(lo, float(np.min(v, where=ok, initial=np.inf)))
    return hi, lo


def _at_rail(starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The runs at a candidate rail that are clipping: those of ``CLIP_RUN`` or
    more samples, or all of them when there are ``MIN_RAIL_PEAKS`` or more."""
    if starts.size >= MIN_RAIL_PEAKS:
        return starts, ends
    long = (ends - starts) >= CLIP_RUN
    return starts[long], ends[long]


def clip_runs(values: np.ndarray, flags: np.ndarray,
              rails: tuple[float, float] | None = None,
              piece: int | None = None) -> list[tuple[int, int]]:
    """Runs ``(start, end)`` of clipped samples at the channel's largest or
    smallest valid value (its rails; a rail at 0 is not one), in order: runs of
    ``CLIP_RUN`` or more samples, or every run at a value met in
    ``MIN_RAIL_PEAKS`` or more runs (module notes).

    Valid samples are those with ``flags == 0``; ``rails`` (largest, smallest)
    when already known. Scanned ``piece`` samples at a time: no temporaries of
    the channel's length.
    """
    def valid_of(a: int, b: int) -> np.ndarray:
        return flags[a:b] == 0

    hi, lo = rails if rails is not None else _rails(values, valid_of, piece)
    out: list[tuple[int, int]] = []
    for rail in sorted({hi, lo}):
        if np.isfinite(rail) and rail != 0.0:
            s, e = _at_rail(*_rail_runs(values, valid_of, rail, piece))
            out.extend(zip(s.tolist(), e.tolist(), strict=True))
    return sorted(out)


def clip_mask(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Samples :func:`clip_runs` takes as clipped, as a mask."""
    out = np.zeros(values.size, dtype=bool)
    for s, e in clip_runs(values, np.where(valid, 0, 1).astype(np.uint8)):
        out[s:e] = True
    return out


def find_clipping(values: np.ndarray, valid: np.ndarray,
                  range_mps2: float = math.nan) -> tuple[np.ndarray, tuple[float, ...]]:
    """Clipped samples of one pass's stretch of a channel, and the rails met.

    Parameters
    ----------
    values : ndarray
        The samples (m/s^2).
    valid : ndarray of bool
        Samples that carry a reading (clipped ones included: the rail is
        judged among them).
    range_mps2 : float, optional
        The sensor's declared range (m/s^2; NaN when not declared): every valid
        sample within ``RANGE_SCALING`` of it is at the rail, however few.

    Returns
    -------
    mask : ndarray of bool
        The clipped samples: at the declared range, or at the stretch's largest
        or smallest valid value when :func:`clip_runs`'s rule holds there. A
        rail is the largest value its sensor gives, so within a pass that hits
        it, it is the pass's extreme.
    rails : tuple of float
        The largest and smallest clipped value (m/s^2), sorted; empty when
        none is clipped.
    """
    values = np.asarray(values)
    valid = np.asarray(valid, bool)
    mask = np.zeros(values.size, bool)
    flags = np.where(valid, 0, 1).astype(np.uint8)
    for s, e in clip_runs(values, flags):
        mask[s:e] = True
    if np.isfinite(range_mps2) and range_mps2 > 0:
        with np.errstate(invalid="ignore"):
            mask |= valid & (np.abs(values) >= range_mps2 / RANGE_SCALING)
    if not mask.any():
        return mask, ()
    hit = values[mask]
    rails = {float(np.max(hit)), float(np.min(hit))}
    return mask, tuple(sorted(rails))
