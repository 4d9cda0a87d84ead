"""A uniform sample grid fitted to sample times (a CSV time column, message stamps).

Rows or messages are placed on the grid by rounding: rows out of order go
back in place, missing ones become dropped samples and repeated ones are
dropped; every case is counted for the reader to report.
"""

from __future__ import annotations

import numpy as np

#: A grid longer than this many times the sample count means the times are broken.
MAX_GRID_FACTOR = 4


class GridError(ValueError):
    """The times give no uniform grid; ``t_s`` is where (s from the first), if known."""

    def __init__(self, message: str, t_s: float | None = None):
        super().__init__(message)
        self.t_s = t_s


def fit_grid(t: np.ndarray, time_name: str, what: str) -> tuple[np.ndarray, float]:
    """Grid index of each time in ``t`` (s, any order) and the fitted rate (Hz).

    ``time_name`` and ``what`` word the errors (``time_s``, ``export``).

    Raises
    ------
    GridError
        The times do not advance, or jump further than the samples can fill.
    """
    ts = np.sort(t)
    d = np.diff(ts)
    d = d[d > 0]
    if d.size == 0:
        raise GridError(f"{time_name} does not advance: no sample rate")
    # The lower median: missing rows only lengthen steps, so on an even count the
    # shorter middle step is the period (the mean of 5 ms and 10 ms is not).
    dt = float(np.sort(d)[(d.size - 1) // 2])
    x = ts - ts[0]
    if x[-1] / dt > MAX_GRID_FACTOR * t.size + 1000:
        # Checked before any grid index is made: a huge time would overflow it.
        jump = int(np.argmax(np.diff(x)))
        raise GridError(f"{time_name} jumps by {np.diff(x)[jump]:.6g} s: not a "
                        f"uniformly sampled {what} at {1.0 / dt:g} Hz", float(x[jump]))
    # Refine the period (DAQ times are written rounded, so one step can be off by
    # a per cent): fit it on a span short enough that the current period places
    # every row right, then on a span twice as long, up to the whole record.
    span = 32.0 * dt
    while True:
        near = x <= span
        idx_near = np.rint(x[near] / dt)
        if idx_near.max() > 0:
            slope = float(np.polyfit(idx_near, x[near], 1)[0])
            if abs(slope - dt) < 0.01 * dt:
                dt = slope
        if near.all():
            break
        span *= 2.0
    idx = np.rint((t - ts[0]) / dt).astype(np.int64)
    rate = 1.0 / dt
    if abs(rate - round(rate)) < 1e-6 * rate:
        rate = float(round(rate))
    return idx, rate


def first_of_each(idx: np.ndarray) -> np.ndarray:
    """True for the first sample landing on each grid index (later repeats False)."""
    order = np.argsort(idx, kind="stable")
    uniq = np.ones(idx.size, dtype=bool)
    uniq[order[1:]] = np.diff(idx[order]) != 0
    return uniq
