"""Runs of flagged samples, and clipping: runs at a channel's rail.

A sensor driven past its range holds its extreme value: three or more valid
samples in a row at the channel's largest or smallest value (``CLIP_RUN``)
are taken as clipped. Scanned a piece at a time, so a long channel needs no
temporaries of its own length.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Shortest run at the extreme value taken as clipping.
CLIP_RUN = 3
#: Samples scanned at once (bounds the temporaries).
SCAN_SAMPLES = 1 << 20

__all__ = ["CLIP_RUN", "clip_mask", "clip_runs", "runs"]


def runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) indices of the runs of True in ``mask``."""
    padded = np.zeros(mask.size + 2, dtype=np.int8)  # int8 keeps the temporaries small
    padded[1:-1] = mask
    d = np.diff(padded)
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def _rail_runs(values: np.ndarray, valid_of: Callable[[int, int], np.ndarray], rail: float,
               piece: int | None = None) -> list[tuple[int, int]]:
    """Runs of >= ``CLIP_RUN`` valid samples equal to ``rail``, scanned a piece at a time.

    ``valid_of(a, b)`` gives the validity of samples ``a:b``. A run crossing
    a piece boundary is joined, so the runs are those of the whole channel.
    """
    out: list[tuple[int, int]] = []
    open_at: int | None = None  # start of a run reaching the end of the last piece
    n = values.size
    piece = piece or SCAN_SAMPLES
    for a in range(0, n, piece):
        b = min(n, a + piece)
        starts, ends = runs(valid_of(a, b) & (values[a:b] == rail))
        starts, ends = list(starts + a), list(ends + a)
        if open_at is not None:
            if starts and starts[0] == a:
                starts[0] = open_at
            else:
                starts.insert(0, open_at)
                ends.insert(0, a)
            open_at = None
        if ends and ends[-1] == b and b < n:
            open_at = starts.pop()
            ends.pop()
        out.extend((s, e) for s, e in zip(starts, ends, strict=True) if e - s >= CLIP_RUN)
    return out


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


def clip_runs(values: np.ndarray, flags: np.ndarray,
              rails: tuple[float, float] | None = None,
              piece: int | None = None) -> list[tuple[int, int]]:
    """Runs ``(start, end)`` of >= ``CLIP_RUN`` valid samples at the channel's
    largest or smallest valid value (its rails; a rail at 0 is not one), in order.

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
            out.extend(_rail_runs(values, valid_of, rail, piece))
    return sorted(out)


def clip_mask(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Samples in runs of >= ``CLIP_RUN`` at the channel's largest or smallest value."""
    out = np.zeros(values.size, dtype=bool)
    for s, e in clip_runs(values, np.where(valid, 0, 1).astype(np.uint8)):
        out[s:e] = True
    return out
